// The root's serial end of a run, from a result file: the display solution (the level fits, the leaves'
// values, the triangulations) and the whole results file written, on 1 thread against N, alternated,
// medians. Also checks that the N-thread solution is the 1-thread one bit for bit.
//
//   bench_result RESULT.h5 [--threads N] [--repeats R]      (N default 2, R default 5)
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "bench_timing.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/heap.hpp"
#include "hmcrad/io/results.hpp"
#include "hmcrad/run.hpp"
#include "hmcrad/solution.hpp"

namespace {

using namespace hmcrad;
using bench::Clock;
using bench::median;
using bench::seconds_since;

// The process's CPU time (user + system, all threads): on a machine others are using, N threads' wall
// time shows how many cores they got, their CPU time what the work cost; against one thread's, the
// parallel overhead.
double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

struct Cost {
  double wall = 0, cpu = 0;
};

template <class F>
Cost measure(F&& f) {
  const double c = cpu_seconds();
  const auto t = Clock::now();
  f();
  return {seconds_since(t), cpu_seconds() - c};
}

// Over the file's state, as the writer builds it (no copy); `file` outlives `keep`.
Cost solution_cost(const RunFile& file, int threads, std::optional<Solution>& keep) {
  keep.reset();
  return measure([&] { keep.emplace(file.scene, file.meta, file.state, Estimator::levels, threads); });
}

Cost fit_cost(const RunFile& file, int threads) {
  return measure([&] {
    fit_levels(file.state.forest, file.state.statistics, file.scene, file.state.photons_done,
               file.meta.watts_per_weight, kLevelFitDegree, kLevelFitMaxDegree, threads);
  });
}

Cost write_cost(const RunFile& file, const std::string& out, int threads) {
  return measure([&] { write_run_file(out, false, file.scene, file.meta, file.state, threads); });
}

// "NAME: 1 thread W s (CPU C s), N threads W s (CPU C s), Wx": medians.
void report(const char* name, const std::vector<Cost>& one, const std::vector<Cost>& many, int threads) {
  std::vector<double> w1, c1, wn, cn;
  for (const Cost& c : one) w1.push_back(c.wall), c1.push_back(c.cpu);
  for (const Cost& c : many) wn.push_back(c.wall), cn.push_back(c.cpu);
  std::printf("%s: 1 thread %.3f s (CPU %.3f s), %d threads %.3f s (CPU %.3f s): %.2fx\n", name, median(w1), median(c1),
              threads, median(wn), median(cn), median(w1) / median(wn));
}

// Every vertex value and triangle of every patch, bit for bit.
bool same_solution(const Solution& a, const Solution& b) {
  for (int p = 0; p < int(a.scene().patches.size()); ++p) {
    const PatchTriangulation &x = a.triangulation(p), &y = b.triangulation(p);
    if (x.vertices().size() != y.vertices().size() || x.triangles().size() != y.triangles().size()) return false;
    for (std::size_t i = 0; i < x.vertices().size(); ++i)
      if (std::memcmp(&x.vertices()[i].value, &y.vertices()[i].value, sizeof(Rgb)) != 0) return false;
    for (std::size_t i = 0; i < x.triangles().size(); ++i)
      if (x.triangles()[i].v != y.triangles()[i].v || x.triangles()[i].owner != y.triangles()[i].owner) return false;
  }
  const std::vector<Rgb> &x = a.node_irradiance(), &y = b.node_irradiance();
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(Rgb)) == 0;
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_result RESULT.h5 [--threads N] [--repeats R]\n");
    return 2;
  }
  const std::string path = argv[1];
  int threads = 2, repeats = 5;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--threads") threads = std::max(1, std::atoi(argv[i + 1]));
    else if (flag == "--repeats") repeats = std::max(1, std::atoi(argv[i + 1]));
  }
  keep_freed_memory();  // the heap as `hmcrad run` sets it up (huge pages, nothing trimmed)
  enable_ftz_daz();     // as the root's thread runs when it writes the result
  try {
    const RunFile file = read_run_file(path);
    const std::string out =
        (std::filesystem::temp_directory_path() / ("bench_result-" + std::to_string(getpid()) + ".h5")).string();
    std::printf("%s: %zu patches, %zu nodes, %zu leaves, %llu photons\n", path.c_str(), file.scene.patches.size(),
                file.state.forest.size(), file.state.forest.current_count(),
                (unsigned long long)file.state.photons_done);
    std::optional<Solution> one, many;
    std::vector<Cost> f1, fn, s1, sn, w1, wn;
    for (int r = 0; r < repeats; ++r) {  // alternating, so neither always runs first or warm
      f1.push_back(fit_cost(file, 1));
      fn.push_back(fit_cost(file, threads));
      s1.push_back(solution_cost(file, 1, one));
      sn.push_back(solution_cost(file, threads, many));
      w1.push_back(write_cost(file, out, 1));
      wn.push_back(write_cost(file, out, threads));
    }
    std::filesystem::remove(out);
    std::printf("medians of %d, alternated (load average %s)\n", repeats, load_average().c_str());
    report("level fits", f1, fn, threads);
    report("display solution (fits, leaves, triangulations)", s1, sn, threads);
    report("results file written", w1, wn, threads);
    std::printf("same solution on 1 and %d threads: %s\n", threads, same_solution(*one, *many) ? "yes" : "NO");
    return same_solution(*one, *many) ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_result: %s\n", e.what());
    return 2;
  }
}
