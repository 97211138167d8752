#include "hmcrad/run.hpp"

#include <sched.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <span>
#include <sstream>
#include <thread>

#include <cereal/archives/portable_binary.hpp>
#include <cereal/types/vector.hpp>

#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/fault.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/heap.hpp"
#include "hmcrad/io/results.hpp"
#include "hmcrad/progress.hpp"
#include "hmcrad/provenance.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/run_state.hpp"
#include "hmcrad/settings.hpp"
#include "hmcrad/statistics.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/trace_stats.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

namespace {

volatile std::sig_atomic_t g_stop_requested = 0;
extern "C" void on_stop_signal(int) { g_stop_requested = 1; }

using Clock = std::chrono::steady_clock;

// When the program started (its static initialisation, after the dynamic loader): the origin of the
// run's timeline (Loop::Timeline).
const Clock::time_point g_program_start = Clock::now();

// The root checks what only it can see (output paths); every rank learns the verdict.
std::string check_outputs(const RunOptions& o, const std::string& checkpoint) {
  namespace fs = std::filesystem;
  if (fs::exists(o.out) && !o.force)
    return o.out + ": a result already exists; pass --force to replace it or choose another --out";
  // A checkpoint this run did not write is someone's work: continue it, or replace it knowingly.
  std::error_code ec;
  if (fs::exists(checkpoint) && !o.force && !(!o.resume.empty() && fs::equivalent(o.resume, checkpoint, ec)))
    return checkpoint + ": a checkpoint of an earlier run exists; continue it with --resume " + checkpoint +
           ", or pass --force to replace it";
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

// Like agree_on_error, for errors any rank may see alone (reading a checkpoint on its own node):
// each rank that failed says so, and every rank learns that one did.
bool agree_on_any_error(const Comm& comm, const std::string& error) {
  const bool failed = comm.any(!error.empty());
  if (!error.empty()) {
    if (comm.is_root()) std::fprintf(stderr, "hmcrad: %s\n", error.c_str());
    else std::fprintf(stderr, "hmcrad: rank %d: %s\n", comm.rank(), error.c_str());
  }
  return failed;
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

// A setting's value as it would be typed after its flag.
std::string typed(const Setting& def, const SettingValue& v) {
  if (const auto* t = std::get_if<std::string>(&v)) return *t;
  return def.format(v);
}

// Refuses a checkpoint that is not a continuation of this run: another scene, or any setting that
// affects the result (every one in the table of settings but `photons`) with another value.
std::string check_resume(const RunFile& ck, const Scene& scene, const Criterion& criterion) {
  if (!ck.checkpoint) return ck.path + ": this is a finished result, not a checkpoint; nothing to resume";
  if (ck.scene.text != scene.text)
    return ck.path + ": checkpoint is from another scene (" + ck.scene.path + "); resume with that scene file";
  for (const Setting& def : settings()) {
    if (!def.fixed_on_resume) continue;
    const SettingValue was = def.get(ck.scene.settings), now = def.get(scene.settings);
    if (was == now) continue;
    return ck.path + ": the checkpoint was run with " + std::string(def.name) + " " + def.format(was) +
           ", this run has " + def.format(now) + "; a resume must keep every setting that affects the result" +
           (def.flag ? ": resume with " + def.flag_name() + " " + typed(def, was) : "");
  }
  if (ck.meta.criterion.stages != criterion.stages)
    return ck.path + ": the checkpoint was run with another stage table (/run/stages); resume with the same stages";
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

// More threads than the cores this rank may run on share them: mpirun binds a rank to one core by
// default, which makes `--threads 2` no faster than 1. Said once per rank that has the problem.
void warn_if_threads_share_cores(int threads) {
  const int cores = default_threads();
  if (threads <= cores) return;
  std::fprintf(stderr,
               "hmcrad: warning: %d threads on %d core(s) (this process's CPU affinity); under mpirun give each "
               "rank its cores, e.g. mpirun --map-by slot:PE=%d, or --bind-to none\n",
               threads, cores, threads);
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
  // Where a rank's wall time goes, in µs since the program started: MPI started and the scene read
  // (run() entered), the tracer's BVH built, the first epoch closed, the last epoch closed. Printed
  // by the root with its own end (the result written), so the time outside the epochs can be seen.
  struct Timeline {
    static std::uint64_t now() {
      return std::uint64_t(std::chrono::duration<double, std::micro>(Clock::now() - g_program_start).count());
    }
    std::uint64_t entered = now(), ready = 0, first_epoch = 0, last_epoch = 0;
  } timeline;
  bool wrote_checkpoint = false;                  // this run wrote checkpoint_path (or resumed from it)

  // Root: the error of the current state against the reference, recorded in the epoch's history.
  void measure(EpochRecord& record) {
    const auto t0 = Clock::now();
    const Solution now(scene, meta, state);
    record.error = reference->error(field_of(now, false)).combined;
    record.error_interpolated = reference->error(field_of(now, true)).combined;
    measuring_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }

  void load_reference(const std::string& path) {
    if (path == "closed-form") {
      require_closed_form_exact(scene, scene.path);
      reference = std::make_unique<ReferenceSamples>(scene, closed_form_field(scene));
      return;
    }
    reference_solution = std::make_unique<Solution>(Solution::load(path));
    check_same_surfaces(reference_solution->scene(), scene, path);
    reference = std::make_unique<ReferenceSamples>(scene, field_of(*reference_solution, false));
  }

  void write_checkpoint() {
    if (comm.is_root()) write_run_file(checkpoint_path, true, scene, meta, state);
    wrote_checkpoint = true;
  }

  int execute() {
    const Geometry geometry(scene);
    const Tracer tracer(scene, geometry);
    meta.watts_per_weight = tracer.watts_per_weight();
    timeline.ready = Timeline::now();
    enable_ftz_daz();
    const std::uint64_t total = scene.settings.photons;
    Progress progress(total, options.quiet || !comm.is_root());
    const auto start = Clock::now();
    const double seconds_before = state.seconds;
    auto last_checkpoint = start;
    std::uint64_t epochs_since_checkpoint = 0;
    EpochTally tally;
    std::vector<EpochTally> thread_tallies;
    const int threads = options.threads > 0 ? options.threads : default_threads();
    warn_if_threads_share_cores(threads);
    const SlowDown slow = test_slow_down(comm.rank());
    std::uint64_t traced = 0;  // photons this rank traced
    progress.update(state.photons_done, state.forest.current_count());
    TracedAhead ahead;
    // A uniform grid makes no decisions, so its epochs only need to end where errors are measured.
    const auto epoch_last = [&](std::uint64_t first) {
      return uniform && scene.settings.epoch_photons == 0 ? std::min(total, next_measure_point(first))
                                                          : epoch_end(first, total, scene.settings.epoch_photons, state.forest);
    };
    while (state.photons_done < total) {
      const std::uint64_t end = epoch_last(state.photons_done);
      tally.reset(state.forest.size());
      ExactStats stats;
      const EpochWork work{state.photons_done, end, threads, slow, &thread_tallies,
                           int(state.epochs_done % Comm::kCounters), &ahead};
      traced += trace_epoch(comm, tracer, state.forest, work, tally, stats);
      // The next epoch, traced ahead while this one closes (none after the last).
      const LookAhead next{&tracer, {end, end < total ? epoch_last(end) : end, threads, slow, nullptr,
                                     int((state.epochs_done + 1) % Comm::kCounters), &ahead}};
      const std::uint64_t splits = close_epoch(comm, state, tally, stats, uniform ? nullptr : &criterion,
                                               scene.settings.max_nodes, end, &next);
      state.photons_done = end;
      ++state.epochs_done;
      state.seconds = seconds_before + std::chrono::duration<double>(Clock::now() - start).count() - measuring_seconds;
      const std::uint64_t leaves = state.forest.current_count();
      if (comm.is_root()) {
        EpochRecord record{end, leaves, state.forest.size(), splits, state.seconds, -1, -1};
        if (reference && (end == total || next_measure_point(end - 1) == end)) measure(record);
        state.history.push_back(record);
      }
      progress.update(end, leaves);
      if (!timeline.first_epoch) timeline.first_epoch = Timeline::now();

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
    progress.finish(state.photons_done, state.forest.current_count());
    timeline.last_epoch = Timeline::now();
    // The epochs' buffers go back to the heap before the result is written, whose allocations then
    // reuse their pages, touched already, instead of fresh ones (in this VM about 1 ms a fresh MB: the
    // root's end of a 1-rank office run 0.34 -> 0.30 s, docs/performance.md "The root's end, accounted").
    ahead.join();
    std::vector<std::vector<Hit>>().swap(ahead.hits);
    tally = EpochTally();
    std::vector<EpochTally>().swap(thread_tallies);
    const std::vector<std::uint64_t> per_rank = comm.gather(traced);
    std::vector<std::vector<std::uint64_t>> times;
    for (std::uint64_t t : {timeline.entered, timeline.ready, timeline.first_epoch, timeline.last_epoch})
      times.push_back(comm.gather(t));
    if (comm.is_root()) {
      finish(per_rank, threads);
      print_timeline(times);
    }
    return 0;
  }

  // One line: each rank's timeline, then the root's end, in seconds since the program started.
  static void print_timeline(const std::vector<std::vector<std::uint64_t>>& times) {
    const double written = double(Timeline::now()) * 1e-6;
    std::string line;
    for (std::size_t r = 0; r < times[0].size(); ++r) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s%zu: %.3f %.3f %.3f %.3f", r ? "; " : " ", r, double(times[0][r]) * 1e-6,
                    double(times[1][r]) * 1e-6, double(times[2][r]) * 1e-6, double(times[3][r]) * 1e-6);
      line += buf;
    }
    std::printf("hmcrad: timeline, s since each rank's start (scene and MPI ready, tracer ready, first epoch closed, "
                "last epoch closed):%s; result written at %.3f s\n",
                line.c_str(), written);
  }

  void finish(const std::vector<std::uint64_t>& per_rank, int threads) const {
    // The other ranks on this node have finished and sleep until the root is done (Comm's destructor):
    // their cores build the display solution too, within what this process may run on.
    const int result_threads = std::max(1, std::min(threads * comm.node_size(), default_threads()));
    write_run_file(options.out, false, scene, meta, state, result_threads);
    std::error_code ec;
    if (wrote_checkpoint) {  // superseded by the result, with what a killed writer of it left behind
      std::filesystem::remove(checkpoint_path, ec);
      std::filesystem::remove(checkpoint_path + ".tmp", ec);
    }
    const TraceStats t = state.stats.totals();
    std::printf("hmcrad: wrote %s: %zu leaves, %zu nodes, %llu photons, %.2f s on %d rank(s)\n",
                options.out.c_str(), state.forest.current_count(), state.forest.size(),
                (unsigned long long)state.photons_done, state.seconds, comm.size());
    // Which rank traced what depends on their speed (chunks are taken at run time); the result does not.
    std::string shares;
    for (std::uint64_t n : per_rank) shares += " " + std::to_string(n);
    std::printf("hmcrad: photons traced this segment per rank (%d thread(s) each):%s\n", threads, shares.c_str());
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

int default_threads() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

SlowDown test_slow_down(int rank) {
  const char* v = std::getenv("HMCRAD_TEST_SLOW_RANK");
  SlowDown slow;
  int r = -1;
  if (v && std::sscanf(v, "%d:%lf", &r, &slow.microseconds_per_photon) == 2 && r == rank) return slow;
  return {};
}

namespace {

// Chunks small enough that the last ones even out the ranks' and threads' finishing times, large
// enough that taking one (a one-sided atomic over MPI) is rare next to tracing it: about 16 per
// worker in an epoch, between 64 and 4096 photons.
std::uint64_t chunk_size(std::uint64_t photons, std::uint64_t workers) {
  return std::clamp<std::uint64_t>(photons / (16 * workers), 64, 4096);
}

// The chunk after one that left `remaining` photons of the epoch untaken (as this worker saw it): a
// share of what remains, never more than the chunk before, so the chunks shrink towards 64 photons at
// the end of the epoch (guided self-scheduling). A rank that runs out of chunks waits in the reduce
// for the others' last chunk: with 4096-photon chunks that was up to 9 ms an epoch on the 2006-patch
// scene, with 64-photon ones it is about 0.15 ms (docs/performance.md, "The end of an epoch").
std::uint64_t tail_chunk(std::uint64_t remaining, std::uint64_t workers, std::uint64_t chunk) {
  return std::clamp<std::uint64_t>(remaining / (4 * workers), 64, std::max<std::uint64_t>(chunk, 64));
}

}  // namespace

void TracedAhead::resize(int threads) {
  hits.resize(std::size_t(threads));
  stats.resize(std::size_t(threads));
  photons.resize(std::size_t(threads), 0);
  running.resize(std::size_t(threads));
  rest.resize(std::size_t(threads), {0, 0});
}

void TracedAhead::join() {
  for (std::thread& t : running)
    if (t.joinable()) t.join();
}

void TracedAhead::clear() {
  for (std::vector<Hit>& h : hits) h.clear();
  for (ExactStats& s : stats) s = ExactStats{};
  std::fill(photons.begin(), photons.end(), 0);
  std::fill(rest.begin(), rest.end(), std::array<std::uint64_t, 2>{0, 0});
}

namespace {

// Several photons in flight (Tracer::trace_range): the same hits and stats as one by one.
void trace_photons(const Tracer& tracer, std::uint64_t first, std::uint64_t last, auto& sink, ExactStats& stats) {
  tracer.trace_range(first, last, sink, stats);
}

// Takes chunks of `work`'s photons from its counter and traces them into `sink`, until the counter
// runs out or `stop()` says to. Without `rest`, stop() is asked before each chunk; with it, every
// kStopCheck photons too, and the part of the chunk not traced is left in `rest` (photons [first,
// last) of the run), so that a rank tracing ahead answers the root's decision within a few photons.
// Returns the photons traced.
constexpr std::uint64_t kStopCheck = 64;
template <class Sink, class Stop>
std::uint64_t trace_chunks(const Comm& comm, const Tracer& tracer, const EpochWork& work, std::uint64_t chunk,
                           Sink& sink, ExactStats& stats, Stop stop, std::array<std::uint64_t, 2>* rest = nullptr) {
  const std::uint64_t photons = work.last - work.first;
  const std::uint64_t workers = std::uint64_t(comm.size()) * std::uint64_t(std::max(1, work.threads));
  std::uint64_t traced = 0;
  while (!stop()) {
    const std::uint64_t at = comm.fetch_add_counter(work.counter, chunk);
    if (at >= photons) break;
    const std::uint64_t end = std::min(photons, at + chunk);
    chunk = tail_chunk(photons - end, workers, chunk);
    if (work.slow.microseconds_per_photon > 0)
      std::this_thread::sleep_for(
          std::chrono::duration<double, std::micro>(work.slow.microseconds_per_photon * double(end - at)));
    if (!rest) {
      trace_photons(tracer, work.first + at, work.first + end, sink, stats);
      traced += end - at;
      continue;
    }
    for (std::uint64_t i = work.first + at; i < work.first + end; i += kStopCheck) {
      const std::uint64_t last = std::min(work.first + end, i + kStopCheck);
      trace_photons(tracer, i, last, sink, stats);
      traced += last - i;
      if (last < work.first + end && stop()) {
        *rest = {last, work.first + end};
        return traced;
      }
    }
  }
  return traced;
}

// Keeps a photon's hits for later (TracedAhead), up to a share of TracedAhead::kBytes.
class KeepSink {
 public:
  explicit KeepSink(std::vector<Hit>& hits) : hits_(hits) {}
  void record(const Hit& hit) { hits_.push_back(hit); }

 private:
  std::vector<Hit>& hits_;
};

// Traces the next epoch ahead (LookAhead) on threads [first_thread, threads) until `stop()`: thread 0,
// if first_thread is 0, is the calling one and returns when it stops; the others are left running
// in the TracedAhead (the next trace_epoch joins them). Each keeps its hits in its own buffer.
template <class Stop>
void trace_ahead(const Comm& comm, const LookAhead& ahead, int first_thread, Stop stop) {
  const EpochWork work = ahead.next;
  const Tracer& tracer = *ahead.tracer;
  TracedAhead& into = *work.ahead;
  const int threads = std::max(1, work.threads);
  into.join();
  into.resize(threads);
  const std::uint64_t chunk = chunk_size(work.last - work.first, std::uint64_t(comm.size()) * std::uint64_t(threads));
  const std::size_t cap = TracedAhead::kBytes / sizeof(Hit) / std::size_t(threads);
  // Everything by value or owned by a caller that outlives the threads (comm, tracer, into).
  const auto worker = [&comm, &tracer, &into, work, chunk, cap, stop](int t) {
    enable_ftz_daz();
    std::vector<Hit>& hits = into.hits[std::size_t(t)];
    KeepSink sink(hits);
    into.photons[std::size_t(t)] += trace_chunks(comm, tracer, work, chunk, sink, into.stats[std::size_t(t)],
                                                 [&] { return hits.size() >= cap || stop(); },
                                                 &into.rest[std::size_t(t)]);
  };
  for (int t = std::max(1, first_thread); t < threads; ++t) into.running[std::size_t(t)] = std::thread(worker, t);
  if (first_thread == 0) worker(0);
}

}  // namespace

std::uint64_t trace_epoch(const Comm& comm, const Tracer& tracer, const Forest& forest, const EpochWork& work,
                          EpochTally& tally, ExactStats& stats) {
  const std::uint64_t photons = work.last - work.first;
  const int threads = std::max(1, work.threads);
  const std::uint64_t chunk = chunk_size(photons, std::uint64_t(comm.size()) * std::uint64_t(threads));
  std::vector<EpochTally> own;
  std::vector<EpochTally>& tallies = work.thread_tallies ? *work.thread_tallies : own;
  tallies.resize(std::size_t(threads - 1));
  std::vector<ExactStats> thread_stats(std::size_t(threads - 1));
  std::vector<std::uint64_t> traced(std::size_t(threads), 0);
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(threads));
  if (work.ahead) work.ahead->resize(threads);
  const auto worker = [&](int t, EpochTally& my_tally, ExactStats& my_stats) {
    try {
      enable_ftz_daz();  // per thread, as Embree asks
      TallySink sink(forest, my_tally);
      if (work.ahead) {  // what this thread traced ahead, counted in the structure it was traced for
        if (std::thread& h = work.ahead->running[std::size_t(t)]; h.joinable()) h.join();
        for (const Hit& hit : work.ahead->hits[std::size_t(t)]) sink.record(hit);
        my_stats.merge(work.ahead->stats[std::size_t(t)]);
        traced[std::size_t(t)] += work.ahead->photons[std::size_t(t)];
        const auto [first, last] = work.ahead->rest[std::size_t(t)];  // the chunk it stopped in
        trace_photons(tracer, first, last, sink, my_stats);
        traced[std::size_t(t)] += last - first;
      }
      traced[std::size_t(t)] += trace_chunks(comm, tracer, work, chunk, sink, my_stats, [] { return false; });
    } catch (...) {
      errors[std::size_t(t)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) {
    tallies[std::size_t(t - 1)].reset(tally.node_count());
    pool.emplace_back(worker, t, std::ref(tallies[std::size_t(t - 1)]), std::ref(thread_stats[std::size_t(t - 1)]));
  }
  worker(0, tally, stats);
  for (std::thread& th : pool) th.join();
  if (work.ahead) {
    work.ahead->join();  // (a worker that failed may not have)
    work.ahead->clear();
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  // Exact integer sums: the order does not change them; thread order keeps it plain.
  for (int t = 1; t < threads; ++t) {
    tally.merge(tallies[std::size_t(t - 1)]);
    stats.merge(thread_stats[std::size_t(t - 1)]);
  }
  std::uint64_t total = 0;
  for (std::uint64_t n : traced) total += n;
  return total;
}

namespace {

// The exchange carries the rows an epoch touched as (id, fields) records gathered on the root when
// that is less than the dense tally MPI_Reduce would carry: records of 8 x (1 + kFields) bytes for the
// rows each rank touched, summed over ranks, against 8 x kFields bytes for every node. Small epochs
// on large forests (early epochs; many patches) touch a fraction of the rows; late epochs of a
// converged forest touch most of them and take the dense reduce (docs/performance.md).
bool sparse_pays(std::uint64_t touched_over_ranks, std::size_t nodes) {
  const std::uint64_t sparse = touched_over_ranks * (EpochTally::kFields + 1);
  return sparse < std::uint64_t(nodes) * EpochTally::kFields && sparse < std::uint64_t(1) << 30;
}

}  // namespace

std::uint64_t close_epoch(const Comm& comm, RunState& state, EpochTally& tally, const ExactStats& stats,
                          const Criterion* criterion, std::uint64_t max_nodes, std::uint64_t photon_now,
                          const LookAhead* ahead) {
  advise_huge_pages();
  const auto t0 = Clock::now();
  const bool look_ahead = ahead && ahead->next.ahead && ahead->next.last > ahead->next.first;
  std::vector<NodeId> touched = tally.touched();
  std::vector<std::uint64_t> energy = stats.data;
  if (!comm.is_root()) fault_point("reduce");  // fault tests hold a rank here to kill it mid-reduce
  comm.reduce_sum_to_root(energy);
  const std::uint64_t touched_over_ranks = comm.sum(touched.size());
  std::uint64_t bytes_in = energy.size() * sizeof(std::uint64_t);
  if (comm.size() > 1 && sparse_pays(touched_over_ranks, tally.node_count())) {
    const std::vector<std::uint64_t> records = comm.gather_all(tally.pack(touched));
    if (comm.is_root()) {
      // The root's own rows are in place; the others' (its own records come first) are added. The
      // tally lists the rows it touched as it goes, which touched() sorts, or finds by a scan of the
      // hit column where that is cheaper than sorting every rank's ids, repeats and all.
      const std::size_t own = touched.size() * (EpochTally::kFields + 1);
      tally.add_packed(std::span<const std::uint64_t>(records).subspan(own));
      touched = tally.touched();
    }
    bytes_in += touched_over_ranks * (EpochTally::kFields + 1) * sizeof(std::uint64_t);
  } else if (comm.size() > 1) {
    comm.reduce_sum_to_root(tally.data());
    if (comm.is_root()) touched = tally.touched();
    bytes_in += tally.data().size() * sizeof(std::uint64_t);
  }
  const auto t1 = Clock::now();
  std::string bytes;
  if (comm.is_root()) {
    if (look_ahead) {  // the root's other threads trace ahead while this one decides
      ahead->next.ahead->stop = false;
      TracedAhead* into = ahead->next.ahead;
      trace_ahead(comm, *ahead, 1, [into] { return into->stop.load(std::memory_order_relaxed); });
    }
    for (std::size_t i = 0; i < energy.size(); ++i) state.stats.data[i] += energy[i];
    state.statistics.add(state.forest, tally, touched);
    std::vector<NodeId> splits;
    if (criterion)
      splits = decide_splits(state.forest, state.statistics, *criterion, photon_now, max_nodes, state.refine,
                             touched_current(state.forest, touched));
    bytes = serialise_splits(splits);
    // Every rank has stopped taking this epoch's chunks (the reduce is done); the epoch after next,
    // the next to use this counter, starts only after the broadcast.
    comm.reset_counter(state.epochs_done % Comm::kCounters);
    if (look_ahead) ahead->next.ahead->stop = true;
  }
  const auto t2 = Clock::now();
  if (comm.is_root() || !look_ahead) {
    comm.broadcast(bytes);
  } else {  // this rank traces ahead until the decision arrives
    comm.start_receive();
    trace_ahead(comm, *ahead, 0, [&comm] { return comm.received(); });
    bytes = comm.finish_receive();
  }
  const std::vector<NodeId> splits = deserialise_splits(bytes);
  for (NodeId id : splits) {
    state.forest.split(id, photon_now);
    if (comm.is_root()) state.statistics.after_split(state.forest, id);
  }
  const auto t3 = Clock::now();
  state.reduce_seconds += std::chrono::duration<double>(t1 - t0).count();
  state.decide_seconds += std::chrono::duration<double>(t2 - t1).count();
  state.broadcast_seconds += std::chrono::duration<double>(t3 - t2).count();
  state.bytes_reduced += bytes_in;
  state.bytes_broadcast += bytes.size() + sizeof(std::uint64_t);
  return splits.size();
}

void request_stop() { g_stop_requested = 1; }

void install_stop_handlers() {
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGUSR1, on_stop_signal);
}

std::string default_checkpoint_path(const std::string& out) {
  std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".checkpoint.h5")).string();
}

int run(const Scene& scene, const RunOptions& options, const Comm& comm) {
  install_stop_handlers();  // again, in case a caller did not: harmless
  keep_freed_memory();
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
      if (comm.is_root()) error = check_resume(ck, scene, loop.criterion);
      loop.state = std::move(ck.state);
      std::error_code ec;
      loop.wrote_checkpoint = std::filesystem::equivalent(options.resume, loop.checkpoint_path, ec);
      if (!comm.is_root()) loop.state.statistics = {};  // the root's alone
    } catch (const InputError& e) {
      error = e.what();
    }
    if (agree_on_any_error(comm, error)) return kExitInputError;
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
    if (comm.is_root()) loop.state.statistics.resize(loop.state.forest.size());
    // The starting forest depends on every patch's start depth, so its size is checked once built.
    if (loop.state.forest.size() > scene.settings.max_nodes &&
        agree_on_error(comm, scene.path + ": the starting forest has " + std::to_string(loop.state.forest.size()) +
                                 " nodes, more than max_nodes " + std::to_string(scene.settings.max_nodes) +
                                 "; lower min_depth or raise max_nodes"))
      return kExitInputError;
  }
  // Splits append 16 nodes each to the forest's arrays and the root's statistics. Grown by doubling,
  // each array was copied whenever it filled, in the split's epoch: on the office at 3x10^6 photons
  // two epochs' splits took 14 and 35 ms instead of about 1 ms (docs/performance.md, "Room for the
  // forest"). Reserved for max_nodes once (the node's ranks sharing the cap), they never move;
  // untouched, the room costs no memory. Where the system refuses it, they grow as before. (The
  // tallies are not reserved: measured, their tracing was slower.)
  if (!loop.uniform) {
    const std::size_t bytes = Forest::kBytesPerNode + (comm.is_root() ? NodeStatistics::kBytesPerNode : 0);
    const std::size_t room = reservable_count(scene.settings.max_nodes, bytes * std::size_t(comm.node_size()));
    try {
      loop.state.forest.reserve(room);
      if (comm.is_root()) loop.state.statistics.reserve(room);
    } catch (const std::bad_alloc&) {  // refused: the arrays grow as before
    }
    advise_huge_pages();  // the room beyond the heap's advised start, before its first page is touched
  }
  // What fails now (a full disk, a write error on the root) is seen by one rank while the others wait
  // in a collective: end them all, with this rank's message, rather than let the job hang.
  try {
    return loop.execute();
  } catch (const std::exception& e) {
    if (comm.size() == 1) throw;
    std::fprintf(stderr, "hmcrad: error on rank %d: %s; ending every rank\n", comm.rank(), e.what());
    std::fflush(stderr);
    comm.abort(1);
  }
}

}  // namespace hmcrad
