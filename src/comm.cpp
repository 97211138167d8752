#include "hmcrad/comm.hpp"

// The C API only: without these, mpi.h pulls in the deprecated C++ bindings and their library.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <dirent.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

namespace hmcrad {

// Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE; MPICH's hydra and srun with PMI-1/2 set PMI_SIZE; PMIx
// launchers (srun --mpi=pmix, prterun) set PMIX_RANK; a process inside a Slurm job step has
// SLURM_PROCID. HMCRAD_MPI=1 forces MPI on (a launcher this list misses), HMCRAD_MPI=0 off.
bool Comm::launched_by_mpi() {
  if (const char* force = std::getenv("HMCRAD_MPI")) return std::string(force) != "0";
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMI_RANK", "PMIX_RANK", "SLURM_PROCID"})
    if (std::getenv(var)) return true;
  return false;
}

struct Comm::Window {
  MPI_Win win = MPI_WIN_NULL;
  std::uint64_t* counter = nullptr;  // on the root: kCounters of them
};

// The size of the root's next broadcast, arriving through MPI_Ibcast. Every broadcast() sends its
// size through MPI_Ibcast too: MPI matches a non-blocking collective only with non-blocking ones.
struct Comm::Receipt {
  MPI_Request request = MPI_REQUEST_NULL;
  std::uint64_t size = 0;
  bool started = false, arrived = false;
};

Comm::Comm() = default;

Comm::Comm(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised && !launched_by_mpi()) return;  // one rank, no MPI
  if (!initialised) {
    // Serialised: every call goes through mpi_mutex_ (the counter and the look-ahead use MPI from several threads).
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
    owns_mpi_ = true;
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  if (size_ == 1) return;
  MPI_Comm node = MPI_COMM_NULL;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &node);
  MPI_Comm_size(node, &node_size_);
  MPI_Comm_free(&node);
  window_ = std::make_unique<Window>();
  receipt_ = std::make_unique<Receipt>();
  const MPI_Aint bytes = is_root() ? MPI_Aint(kCounters * sizeof(std::uint64_t)) : 0;
  MPI_Win_allocate(bytes, sizeof(std::uint64_t), MPI_INFO_NULL, MPI_COMM_WORLD, &window_->counter, &window_->win);
  if (is_root()) std::fill_n(window_->counter, kCounters, std::uint64_t(0));
  MPI_Barrier(MPI_COMM_WORLD);          // the counter is 0 before anyone reads it
  MPI_Win_lock_all(0, window_->win);  // one passive-target access epoch for the whole run
}

namespace {

// A barrier that sleeps between its tests. Open MPI's blocking calls poll without pause, so a rank that
// waited in MPI_Win_free's barrier while the root wrote the result kept its core busy all that time
// (a 2-rank office run: the waiting rank's user time 0.34 s, 0.20 s with this; docs/performance.md,
// "The end on every core of the job"); sleeping 1 ms between tests leaves the core to the root's
// threads and adds at most about 1 ms to the job.
void quiet_barrier() {
  MPI_Request request = MPI_REQUEST_NULL;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  for (int done = 0;;) {
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

}  // namespace

Comm::~Comm() {
  if (window_) {
    quiet_barrier();
    MPI_Win_unlock_all(window_->win);
    MPI_Win_free(&window_->win);
  }
  int finalised = 0;
  if (!owns_mpi_) return;
  MPI_Finalized(&finalised);
  if (finalised) return;
  // Open MPI's MPI_Finalize tells the launcher's PMIx server over a loopback TCP socket that this
  // process leaves: first one-way messages (its event registrations withdrawn), then a request it
  // waits on. PMIx sets no TCP_NODELAY on that socket, so Nagle's algorithm holds the request back
  // until the server acknowledges the one-way message, which Linux delays by 40 ms: MPI_Finalize took
  // 50-60 ms on any rank count, 5-14 ms without Nagle (docs/performance.md, "The root's end,
  // accounted"). A job pays it once in its serial end; nothing else of MPI's is changed by it.
  disable_nagle_on_tcp_sockets();
  MPI_Finalize();
}

int Comm::disable_nagle_on_tcp_sockets() {
  DIR* dir = opendir("/proc/self/fd");
  if (!dir) return 0;  // no /proc: MPI_Finalize is only slower
  int changed = 0;
  const int own = dirfd(dir);
  for (const dirent* e; (e = readdir(dir));) {
    if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
    const int fd = std::atoi(e->d_name);
    int type = 0;
    socklen_t length = sizeof type;
    if (fd == own || getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &length) != 0 || type != SOCK_STREAM) continue;
    sockaddr_storage address{};
    length = sizeof address;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0 ||
        (address.ss_family != AF_INET && address.ss_family != AF_INET6))
      continue;  // a Unix-domain stream socket has no Nagle
    const int on = 1;
    if (setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &on, sizeof on) == 0) ++changed;
  }
  closedir(dir);
  return changed;
}

std::uint64_t Comm::fetch_add_counter(int c, std::uint64_t n) const {
  if (!window_) return local_counter_[c].fetch_add(n, std::memory_order_relaxed);
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  std::uint64_t before = 0;
  MPI_Fetch_and_op(&n, &before, MPI_UINT64_T, 0, MPI_Aint(c), MPI_SUM, window_->win);
  MPI_Win_flush(0, window_->win);
  return before;
}

void Comm::reset_counter(int c) const {
  if (!window_) {
    local_counter_[c].store(0, std::memory_order_relaxed);
    return;
  }
  const std::uint64_t zero = 0;
  std::uint64_t before = 0;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // the root's other threads may be taking chunks
  MPI_Fetch_and_op(&zero, &before, MPI_UINT64_T, 0, MPI_Aint(c), MPI_REPLACE, window_->win);
  MPI_Win_flush(0, window_->win);
}

std::uint64_t Comm::sum(std::uint64_t value) const {
  std::uint64_t total = value;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  if (size_ > 1) MPI_Allreduce(&value, &total, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
  return total;
}

std::vector<std::uint64_t> Comm::gather_all(const std::vector<std::uint64_t>& mine) const {
  if (size_ == 1) return mine;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(is_root() ? std::size_t(size_) : 0), offsets;
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<std::uint64_t> out;
  if (is_root()) {
    offsets.resize(counts.size());
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += std::size_t(counts[r]);
    }
    out.resize(total);
  }
  MPI_Gatherv(mine.data(), n, MPI_UINT64_T, out.data(), counts.data(), offsets.data(), MPI_UINT64_T, 0,
              MPI_COMM_WORLD);
  return out;
}

std::vector<std::uint64_t> Comm::gather(std::uint64_t value) const {
  std::vector<std::uint64_t> out(is_root() ? std::size_t(size_) : 0);
  if (size_ == 1) {
    out[0] = value;
    return out;
  }
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  MPI_Gather(&value, 1, MPI_UINT64_T, out.data(), 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  return out;
}

void Comm::reduce_sum_to_root(std::vector<std::uint64_t>& data) const {
  if (size_ == 1) return;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  // In pieces of 1 MiB. MPI's reduce allocates a buffer of the message's size at the root; with one
  // message per tally, a tally that grew (most epochs add nodes) needed a fresh buffer, and its fresh
  // pages cost a page fault each: 10 to 35 ms for some epochs' 12 MB reduce on the 2006-patch scene,
  // against about 5 ms. Buffers of one size are reused. (Pieces also keep MPI's int counts in range.)
  constexpr std::size_t kChunk = std::size_t(1) << 17;
  for (std::size_t first = 0; first < data.size(); first += kChunk) {
    const int n = static_cast<int>(std::min(kChunk, data.size() - first));
    void* send = is_root() ? MPI_IN_PLACE : static_cast<void*>(data.data() + first);
    MPI_Reduce(send, data.data() + first, n, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
  }
}

void Comm::broadcast(std::string& bytes) const {
  if (size_ == 1) return;
  if (!is_root()) {
    start_receive();
    bytes = finish_receive();
    return;
  }
  std::uint64_t n = bytes.size();
  MPI_Request request = MPI_REQUEST_NULL;
  {
    const std::lock_guard<std::mutex> lock(mpi_mutex_);
    MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &request);
  }
  // Waited for by testing under the lock: the root's other threads may be taking chunks meanwhile.
  for (int done = 0; !done;) {
    const std::lock_guard<std::mutex> lock(mpi_mutex_);
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
  }
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  if (n > 0) MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
}

void Comm::start_receive() const {
  if (size_ == 1) return;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  *receipt_ = Receipt{};
  receipt_->started = true;
  MPI_Ibcast(&receipt_->size, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &receipt_->request);
}

bool Comm::received() const {
  if (size_ == 1) return true;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  if (!receipt_->arrived) {
    int done = 0;
    MPI_Test(&receipt_->request, &done, MPI_STATUS_IGNORE);
    receipt_->arrived = done != 0;
  }
  return receipt_->arrived;
}

std::string Comm::finish_receive() const {
  if (size_ == 1) return {};
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  if (!receipt_->arrived) MPI_Wait(&receipt_->request, MPI_STATUS_IGNORE);
  std::string bytes(receipt_->size, '\0');
  if (!bytes.empty()) MPI_Bcast(bytes.data(), static_cast<int>(bytes.size()), MPI_CHAR, 0, MPI_COMM_WORLD);
  receipt_->arrived = true;  // received() stays true (for threads still looking) until the next start
  return bytes;
}

std::vector<std::string> Comm::gather_to_root(const std::string& text) const {
  if (size_ == 1) return {text};
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  const int n = static_cast<int>(text.size());
  std::vector<int> sizes(is_root() ? size_ : 0), offsets(is_root() ? size_ : 0);
  MPI_Gather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (is_root()) {
    for (int r = 0, at = 0; r < size_; at += sizes[r], ++r) offsets[r] = at;
    all.resize(std::size_t(offsets.back() + sizes.back()));
  }
  MPI_Gatherv(text.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, 0, MPI_COMM_WORLD);
  std::vector<std::string> out;
  for (std::size_t r = 0; r < sizes.size(); ++r) out.push_back(all.substr(std::size_t(offsets[r]), std::size_t(sizes[r])));
  return out;
}

bool Comm::any(bool flag) const {
  int local = flag ? 1 : 0, global = local;
  const std::lock_guard<std::mutex> lock(mpi_mutex_);  // threads tracing ahead may be taking chunks
  if (size_ > 1) MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return global != 0;
}

void Comm::barrier() const {
  const std::lock_guard<std::mutex> lock(mpi_mutex_);
  if (size_ > 1) MPI_Barrier(MPI_COMM_WORLD);
}

void Comm::abort(int code) const {
  if (size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

}  // namespace hmcrad
