#include "hmcrad/comm.hpp"

#include <mpi.h>

#include <algorithm>
#include <cstdlib>

namespace hmcrad {

Comm::Comm(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) MPI_Init(argc, argv);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

Comm::~Comm() {
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (!finalised) MPI_Finalize();
}

void Comm::reduce_sum_to_root(std::vector<std::uint64_t>& data) const {
  if (size_ == 1) return;
  // MPI counts are int: reduce in chunks so that very large forests still work.
  constexpr std::size_t kChunk = std::size_t(1) << 28;
  for (std::size_t first = 0; first < data.size(); first += kChunk) {
    const int n = static_cast<int>(std::min(kChunk, data.size() - first));
    void* send = is_root() ? MPI_IN_PLACE : static_cast<void*>(data.data() + first);
    MPI_Reduce(send, data.data() + first, n, MPI_UINT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
  }
}

void Comm::broadcast(std::string& bytes) const {
  std::uint64_t n = bytes.size();
  if (size_ > 1) MPI_Bcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
  if (size_ == 1) return;
  bytes.resize(n);
  if (n > 0) MPI_Bcast(bytes.data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
}

std::vector<std::string> Comm::gather_to_root(const std::string& text) const {
  if (size_ == 1) return {text};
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
  if (size_ > 1) MPI_Allreduce(&local, &global, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return global != 0;
}

void Comm::barrier() const {
  if (size_ > 1) MPI_Barrier(MPI_COMM_WORLD);
}

void Comm::abort(int code) const {
  if (size_ > 1) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

}  // namespace hmcrad
