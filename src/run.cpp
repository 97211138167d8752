#include "hmcrad/run.hpp"

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <cereal/archives/portable_binary.hpp>
#include <cereal/types/vector.hpp>

#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/io/results.hpp"
#include "hmcrad/progress.hpp"
#include "hmcrad/provenance.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/run_state.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

namespace {

volatile std::sig_atomic_t g_stop_requested = 0;
extern "C" void on_stop_signal(int) { g_stop_requested = 1; }

void install_stop_handlers() {
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGUSR1, on_stop_signal);
}

using Clock = std::chrono::steady_clock;

// The root checks what only it can see (output paths); every rank learns the verdict.
std::string check_outputs(const RunOptions& o, const std::string& checkpoint) {
  namespace fs = std::filesystem;
  if (fs::exists(o.out) && !o.force)
    return o.out + ": a result already exists; pass --force to replace it or choose another --out";
  for (const std::string& path : {o.out, checkpoint}) {
    const std::string probe = path + ".tmp";
    std::ofstream f(probe);
    if (!f) return path + ": cannot write here (does the folder exist and is it writable?)";
    f.close();
    fs::remove(probe);
  }
  return "";
}

// Every rank must agree on an error seen by the root (or by all ranks alike).
bool agree_on_error(const Comm& comm, std::string error) {
  comm.broadcast(error);
  if (!error.empty() && comm.is_root()) std::fprintf(stderr, "hmcrad: %s\n", error.c_str());
  return !error.empty();
}

std::string serialise_splits(const std::vector<NodeId>& splits) {
  std::ostringstream os;
  {
    cereal::PortableBinaryOutputArchive ar(os);
    ar(splits);
  }
  return os.str();
}

std::vector<NodeId> deserialise_splits(const std::string& bytes) {
  std::istringstream is(bytes);
  cereal::PortableBinaryInputArchive ar(is);
  std::vector<NodeId> splits;
  ar(splits);
  return splits;
}

// Refuses a checkpoint that is not a continuation of this run.
std::string check_resume(const RunFile& ck, const Scene& scene, const std::string& method) {
  if (!ck.checkpoint) return ck.path + ": this is a finished result, not a checkpoint; nothing to resume";
  if (ck.scene.text != scene.text)
    return ck.path + ": checkpoint is from another scene (" + ck.scene.path + "); resume with that scene file";
  if (ck.meta.method != method)
    return ck.path + ": checkpoint is from method '" + ck.meta.method + "', not '" + method +
           "'; resume with --method " + ck.meta.method;
  if (ck.scene.settings.seed != scene.settings.seed)
    return ck.path + ": checkpoint has seed " + std::to_string(ck.scene.settings.seed) + ", not " +
           std::to_string(scene.settings.seed);
  if (ck.state.photons_done > scene.settings.photons)
    return ck.path + ": checkpoint is past the requested --photons";
  return "";
}

// A reference is only comparable if it describes the same diffuse surfaces.
void check_same_surfaces(const Scene& reference, const Scene& scene, const std::string& path) {
  bool same = reference.patches.size() == scene.patches.size();
  for (std::size_t p = 0; same && p < scene.patches.size(); ++p)
    same = reference.patches[p].name == scene.patches[p].name &&
           reference.patches[p].shape.origin == scene.patches[p].shape.origin;
  if (!same) throw InputError(path + ": the reference is of another scene (its patches differ); make one with 'hmcrad reference'");
}

struct Loop {
  Loop(const Scene& s, const RunOptions& o, const Comm& c, std::string ck)
      : scene(s), options(o), comm(c), checkpoint_path(std::move(ck)) {}

  const Scene& scene;
  const RunOptions& options;
  const Comm& comm;
  std::string checkpoint_path;
  bool uniform = false;
  Criterion criterion;
  RunMeta meta;
  RunState state;
  std::unique_ptr<Solution> reference_solution;  // root only, with --reference
  std::unique_ptr<ReferenceSamples> reference;
  double measuring_seconds = 0;                   // spent measuring errors: not part of the run's time

  // Root: the error of the current state against the reference, recorded in the epoch's history.
  void measure(EpochRecord& record) {
    const auto t0 = Clock::now();
    const Solution now(RunFile{"", false, scene, meta, state});
    record.error = reference->error(field_of(now, false)).combined;
    record.error_interpolated = reference->error(field_of(now, true)).combined;
    measuring_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }

  void trace_epoch(const Tracer& tracer, std::uint64_t first, std::uint64_t last, EpochTally& tally,
                   ExactStats& stats) const {
    const std::uint64_t n = last - first, p = std::uint64_t(comm.size()), r = std::uint64_t(comm.rank());
    const std::uint64_t mine_first = first + n * r / p, mine_last = first + n * (r + 1) / p;
    TallySink sink(state.forest, tally);
    for (std::uint64_t i = mine_first; i < mine_last; ++i) {
      TraceStats photon;
      tracer.trace(i, sink, photon);
      stats.add(photon);
    }
  }

  // Reduce the epoch onto the root, decide there, broadcast and apply the splits everywhere.
  std::uint64_t close_epoch(EpochTally& tally, ExactStats& stats, std::uint64_t photon_now) {
    const auto t0 = Clock::now();
    std::vector<std::uint64_t>& buffer = tally.data();
    const std::size_t tally_size = buffer.size();
    buffer.insert(buffer.end(), stats.data.begin(), stats.data.end());
    comm.reduce_sum_to_root(buffer);
    const auto t1 = Clock::now();
    std::string bytes;
    if (comm.is_root()) {
      for (std::size_t i = 0; i < stats.data.size(); ++i) state.stats.data[i] += buffer[tally_size + i];
      buffer.resize(tally_size);
      tally.add_to(state.forest);
      std::vector<NodeId> splits;
      if (!uniform) splits = decide_splits(state.forest, criterion, photon_now, scene.settings.max_nodes, state.refine);
      bytes = serialise_splits(splits);
    }
    const auto t2 = Clock::now();
    comm.broadcast(bytes);
    const std::vector<NodeId> splits = deserialise_splits(bytes);
    for (NodeId id : splits) state.forest.split(id, photon_now);
    const auto t3 = Clock::now();
    state.reduce_seconds += std::chrono::duration<double>(t1 - t0).count();
    state.decide_seconds += std::chrono::duration<double>(t2 - t1).count();
    state.broadcast_seconds += std::chrono::duration<double>(t3 - t2).count();
    state.bytes_reduced += buffer.size() * sizeof(std::uint64_t);
    state.bytes_broadcast += bytes.size() + sizeof(std::uint64_t);
    return splits.size();
  }

  void load_reference(const std::string& path) {
    if (path == "closed-form") {
      reference = std::make_unique<ReferenceSamples>(scene, closed_form_field(scene));
      return;
    }
    reference_solution = std::make_unique<Solution>(Solution::load(path));
    check_same_surfaces(reference_solution->scene(), scene, path);
    reference = std::make_unique<ReferenceSamples>(scene, field_of(*reference_solution, false));
  }

  void write_checkpoint() const {
    if (comm.is_root()) write_run_file(checkpoint_path, true, scene, meta, state);
  }

  int execute() {
    const Geometry geometry(scene);
    const Tracer tracer(scene, geometry);
    meta.watts_per_weight = tracer.watts_per_weight();
    enable_ftz_daz();
    const std::uint64_t total = scene.settings.photons;
    Progress progress(total, options.quiet || !comm.is_root());
    const auto start = Clock::now();
    const double seconds_before = state.seconds;
    auto last_checkpoint = start;
    std::uint64_t epochs_since_checkpoint = 0;
    EpochTally tally;
    progress.update(state.photons_done, state.forest.current_nodes().size());
    while (state.photons_done < total) {
      // A uniform grid makes no decisions, so its epochs only need to end where errors are measured.
      const std::uint64_t end = uniform && scene.settings.epoch_photons == 0
                                    ? std::min(total, next_measure_point(state.photons_done))
                                    : epoch_end(state.photons_done, total, scene.settings.epoch_photons);
      tally.reset(state.forest.size());
      ExactStats stats;
      trace_epoch(tracer, state.photons_done, end, tally, stats);
      const std::uint64_t splits = close_epoch(tally, stats, end);
      state.photons_done = end;
      ++state.epochs_done;
      state.seconds = seconds_before + std::chrono::duration<double>(Clock::now() - start).count() - measuring_seconds;
      const std::uint64_t leaves = state.forest.current_nodes().size();
      if (comm.is_root()) {
        EpochRecord record{end, leaves, state.forest.size(), splits, state.seconds, -1, -1};
        if (reference && (end == total || next_measure_point(end - 1) == end)) measure(record);
        state.history.push_back(record);
      }
      progress.update(end, leaves);

      if (end == total) break;
      ++epochs_since_checkpoint;
      const bool periodic =
          comm.is_root() &&
          ((options.checkpoint_every_epochs && epochs_since_checkpoint >= options.checkpoint_every_epochs) ||
           (options.checkpoint_seconds > 0 &&
            std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >= options.checkpoint_seconds));
      const bool stop = comm.any(g_stop_requested != 0);
      if (comm.any(periodic) || stop) {
        write_checkpoint();
        last_checkpoint = Clock::now();
        epochs_since_checkpoint = 0;
        if (stop) {
          progress.finish(end, leaves);
          if (comm.is_root())
            std::fprintf(stderr, "hmcrad: stopped on request at %llu photons; checkpoint %s; continue with --resume %s\n",
                         (unsigned long long)end, checkpoint_path.c_str(), checkpoint_path.c_str());
          return kExitCheckpointed;
        }
      }
    }
    progress.finish(state.photons_done, state.forest.current_nodes().size());
    if (comm.is_root()) finish();
    return 0;
  }

  void finish() const {
    write_run_file(options.out, false, scene, meta, state);
    std::error_code ec;
    std::filesystem::remove(checkpoint_path, ec);  // superseded by the result
    const TraceStats t = state.stats.totals();
    std::printf("hmcrad: wrote %s: %zu leaves, %zu nodes, %llu photons, %.2f s on %d rank(s)\n",
                options.out.c_str(), state.forest.current_nodes().size(), state.forest.size(),
                (unsigned long long)state.photons_done, state.seconds, comm.size());
    if (t.capped_photons)
      std::printf("hmcrad: %llu photons were ended by the path-length cap (max_path_length = %d)\n",
                  (unsigned long long)t.capped_photons, scene.settings.max_path_length);
    if (state.refine.refused_depth)
      std::printf("hmcrad: the depth limit was reached (max_depth = %d): %llu stage tests were skipped on leaves "
                  "there, which have no previews to gauge them\n",
                  scene.settings.max_depth, (unsigned long long)state.refine.refused_depth);
    if (state.refine.refused_nodes)
      std::printf("hmcrad: %llu splits were refused at the node limit (max_nodes = %llu)\n",
                  (unsigned long long)state.refine.refused_nodes, (unsigned long long)scene.settings.max_nodes);
  }
};

}  // namespace

void request_stop() { g_stop_requested = 1; }

std::string default_checkpoint_path(const std::string& out) {
  std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".checkpoint.h5")).string();
}

int run(const Scene& scene, const RunOptions& options, const Comm& comm) {
  install_stop_handlers();
  Loop loop(scene, options, comm,
            options.checkpoint.empty() ? default_checkpoint_path(options.out) : options.checkpoint);
  const std::string method = scene.settings.method;
  loop.meta.method = method;
  loop.meta.ranks = comm.size();
  loop.meta.hosts = comm.gather_to_root(host_name());
  loop.uniform = method == "uniform";
  try {
    if (!loop.uniform) loop.criterion = parse_criterion(method, scene.settings);
  } catch (const InputError& e) {
    agree_on_error(comm, e.what());
    return kExitInputError;
  }
  loop.meta.criterion = loop.criterion;
  if (agree_on_error(comm, comm.is_root() ? check_outputs(options, loop.checkpoint_path) : "")) return kExitInputError;

  if (!options.reference.empty() && comm.is_root()) {
    std::string error;
    try {
      loop.load_reference(options.reference);
    } catch (const InputError& e) {
      error = e.what();
    }
    if (agree_on_error(comm, error)) return kExitInputError;
  } else if (!options.reference.empty()) {
    if (agree_on_error(comm, "")) return kExitInputError;
  }

  if (!options.resume.empty()) {
    std::string error;
    try {
      RunFile ck = read_run_file(options.resume);
      error = check_resume(ck, scene, method);
      loop.state = std::move(ck.state);
    } catch (const InputError& e) {
      error = e.what();
    }
    if (agree_on_error(comm, comm.is_root() ? error : "")) return kExitInputError;
  } else {
    std::vector<Cell> roots;
    std::vector<double> areas;
    for (const Patch& p : scene.patches) {
      roots.push_back(p.shape.is_triangle() ? Cell::triangle : Cell::square);
      areas.push_back(p.shape.area());
    }
    loop.state.forest = loop.uniform ? Forest::uniform(roots, scene.settings.grid_depth)
                                     : Forest::adaptive(roots, scene.settings.max_depth,
                                                        start_depths(areas, scene.settings.min_depth));
  }
  return loop.execute();
}

}  // namespace hmcrad
