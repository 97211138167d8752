#pragma once
// What the tracer counts per node, apart from the forest's structure: the epoch tally the ranks collect
// (exact fixed-point integers, one row of fields per node) and the statistics only the root holds (the
// sums since each node started, and the refinement bookkeeping). Structure of arrays: one array per
// statistic, indexed by NodeId, the same ids as the forest's.
//
// Weights are accumulated as fixed-point integers (2^-32 resolution on relative weights <= 1, see
// Tracer::watts_per_weight), so the sum over ranks and threads is exact and independent of how photons
// were shared among them; the root converts once, in node-id order, when it adds an epoch.
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "hmcrad/basis.hpp"
#include "hmcrad/hit.hpp"
#include "hmcrad/quadtree.hpp"

namespace hmcrad {

inline constexpr double kFixedPointScale = 0x1p32;

// std::llround, inline: to the nearest integer, halves away from zero, for |y| < 2^52. llround is a
// library call, and the tracer makes six of these per hit. The conversion truncates towards zero, and
// y - trunc(y) is exact in double, so the result equals llround's for every such y.
inline std::int64_t round_half_away(double y) {
  const std::int64_t i = static_cast<std::int64_t>(y);
  const double fraction = y - static_cast<double>(i);
  return i + std::int64_t(fraction >= 0.5) - std::int64_t(fraction <= -0.5);
}

// Through int64: weights are far below 2^31, so the value is too, and the signed conversion is one
// instruction where the unsigned one is a compare, a branch and two (the same integer either way).
inline std::uint64_t to_fixed(double w) {
  return static_cast<std::uint64_t>(static_cast<std::int64_t>(w * kFixedPointScale + 0.5));
}
inline double from_fixed(std::uint64_t f) { return static_cast<double>(f) / kFixedPointScale; }
// Signed values (the moments) in the same fields, two's complement: unsigned addition wraps exactly as
// signed addition would, so sums over threads and ranks (MPI_UINT64_T sums) stay exact. |w phi| <= 1,
// so 10^9 hits stay far from 2^63 / 2^32.
inline std::uint64_t to_fixed_signed(double x) {
  return static_cast<std::uint64_t>(round_half_away(x * kFixedPointScale));
}
inline double from_fixed_signed(std::uint64_t f) { return static_cast<double>(static_cast<std::int64_t>(f)) / kFixedPointScale; }

// The exact fields one hit adds to its node's tally row. A new per-node statistic adds its fields
// here, its value in tally_hit, and its column in NodeStatistics (filled in NodeStatistics::add).
struct TallyFields {
  static constexpr int kHits = 0;                        // 1 per hit
  static constexpr int kWeight = kHits + 1;              // kChannels fields: w in fixed point
  static constexpr int kWeightSq = kWeight + kChannels;  // kChannels fields: w^2 in fixed point
  static constexpr int kMoment1 = kWeightSq + kChannels; // kChannels fields: w phi1 (basis.hpp), signed
  static constexpr int kMoment2 = kMoment1 + kChannels;  // kChannels fields: w phi2, signed
  static constexpr int kCount = kMoment2 + kChannels;    // fields per node
};

// `basis`: the node's linear basis at the hit (linear_basis of its own coordinates).
inline void tally_hit(const Hit& hit, const BasisValues& basis, std::uint64_t* row) {
  row[TallyFields::kHits] += 1;
  for (int c = 0; c < kChannels; ++c) {
    row[TallyFields::kWeight + c] += to_fixed(hit.weight[c]);
    row[TallyFields::kWeightSq + c] += to_fixed(hit.weight[c] * hit.weight[c]);
    row[TallyFields::kMoment1 + c] += to_fixed_signed(hit.weight[c] * basis[0]);
    row[TallyFields::kMoment2 + c] += to_fixed_signed(hit.weight[c] * basis[1]);
  }
}

// tally_hit with AVX2 (statistics.cpp): the same twelve products, the same integers (each conversion is
// the scalar one's, exactly: see there) and the same wrapping adds, four fields to an instruction.
// Only on a CPU with AVX2 (tally_hit_vector_available).
void tally_hit_avx2(const Hit& hit, const BasisValues& basis, std::uint64_t* row);
bool tally_hit_vector_available();  // this CPU's (checked once)

// One epoch's hits per node of the current structure: TallyFields::kCount integers per node. It
// remembers which rows it touched, so that clearing it, merging it and packing it for the exchange
// cost what the epoch touched, not what the forest holds; and it keeps its storage from epoch to
// epoch (a forest of 10^5 nodes is 5.6 MB of rows, and fresh pages cost a page fault each).
class EpochTally {
 public:
  static constexpr int kFields = TallyFields::kCount;

  // Empties the tally and sizes it to `node_count` rows.
  void reset(std::size_t node_count);
  std::size_t node_count() const { return data_.size() / kFields; }
  void record(NodeId id, const Hit& hit, const BasisValues& basis) {
    std::uint64_t* r = row(id);
    if (r[TallyFields::kHits] == 0) touched_.push_back(id);
    if (vector_) {
      tally_hit_avx2(hit, basis, r);
    } else {
      tally_hit(hit, basis, r);
    }
  }
  // A row is 104 bytes and rows do not start on cache lines, so it spans two lines or three (half
  // of them do): start loading all of its lines, not only the first.
  void prefetch(NodeId id) const {
    const char* r = reinterpret_cast<const char*>(row(id));
    __builtin_prefetch(r, 1);
    __builtin_prefetch(r + 64, 1);
    __builtin_prefetch(r + sizeof(std::uint64_t) * kFields - 1, 1);
  }
  const std::uint64_t* row(NodeId id) const { return &data_[static_cast<std::size_t>(id) * kFields]; }
  // Adds another tally of the same structure, exactly (a thread's, a rank's).
  void merge(const EpochTally& other);
  // The nodes that received hits, in id order (the rows an exchange must carry).
  std::vector<NodeId> touched() const;
  // Those rows as (id, fields...) records, and adding such records back (exactly).
  std::vector<std::uint64_t> pack(const std::vector<NodeId>& ids) const;
  // Adds packed records to this tally (touched() then lists their rows too).
  void add_packed(std::span<const std::uint64_t> records);

  // Every row, for a dense exchange. Whoever writes through it may touch any row, so the tally
  // forgets which rows it touched and finds them again by looking (touched(), reset()).
  std::vector<std::uint64_t>& data() {
    rows_known_ = false;
    return data_;
  }
  const std::vector<std::uint64_t>& data() const { return data_; }

 private:
  std::uint64_t* row(NodeId id) { return &data_[static_cast<std::size_t>(id) * kFields]; }
  void add_row(NodeId id, const std::uint64_t* fields);

  std::vector<std::uint64_t> data_;
  std::vector<NodeId> touched_;  // the rows with hits, in the order they got their first (if rows_known_)
  bool rows_known_ = true;
  bool vector_ = tally_hit_vector_available();  // record() through tally_hit_avx2
};

// The root's statistics of every node, received since the node's start_photon.
struct NodeStatistics {
  std::vector<std::uint64_t> hits;
  std::vector<Rgb> weight;     // sum of hit weights per channel
  std::vector<Rgb> weight_sq;  // sum of squared hit weights per channel (for the variance criterion)
  // Sums of hit weight x phi1 and x phi2 of the node's own linear basis (basis.hpp), per channel: with
  // `weight`, the moments of the node's linear fit. A deepest node's come from the tally; an ancestor's
  // are its children's mapped into its own basis (child_basis_map) as they are added.
  std::vector<Rgb> moment1, moment2;
  // Hits a node had when its current preview children were created; hits - preview_base is what the
  // children have seen between them.
  std::vector<std::uint64_t> preview_base;
  std::vector<std::uint32_t> next_stage;  // index into the stage table of the next test (refine.hpp)

  std::size_t size() const { return hits.size(); }
  // Grows to `nodes` entries; new nodes start empty (what a node created by a split has seen).
  void resize(std::size_t nodes);
  // Room for `nodes` entries in every array, so that growing up to that size never moves them.
  void reserve(std::size_t nodes);
  static constexpr std::size_t kBytesPerNode =
      2 * sizeof(std::uint64_t) + 4 * sizeof(Rgb) + sizeof(std::uint32_t);

  // Adds a hit total at node `id` (a deepest node) to it and to all of its ancestors; the moments in
  // the basis of `id`, mapped into each ancestor's.
  void add(const Forest& forest, NodeId id, std::uint64_t hits, const Rgb& weight, const Rgb& weight_sq,
           const Rgb& moment1 = {}, const Rgb& moment2 = {});
  // Adds an epoch's (reduced) tally to its nodes and their ancestors, in id order: every row, or only
  // the rows `touched` lists (ascending; the others are empty), which gives the same sums.
  void add(const Forest& forest, const EpochTally& tally);
  void add(const Forest& forest, const EpochTally& tally, const std::vector<NodeId>& touched);
  // After forest.split(id): the previews that became current keep what they collected (already a
  // valid estimate of their own radiosity, moments included, in their own basis) and start their stage
  // table again; new nodes start empty, moments too (as counts: they see only photons after their start).
  void after_split(const Forest& forest, NodeId id);

  // Validates against the structure (checkpoint, results file): one entry per node, finite sums,
  // preview_base <= hits and each node's children holding exactly hits - preview_base. Throws
  // std::runtime_error naming the node and the broken invariant.
  void check(const Forest& forest) const;
};

// Splits `id` on the root, structure and statistics together.
inline void split(Forest& forest, NodeStatistics& statistics, NodeId id, std::uint64_t photon_now) {
  forest.split(id, photon_now);
  statistics.after_split(forest, id);
}

}  // namespace hmcrad
