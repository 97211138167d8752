// Epoch tallies and the root's node statistics: adding epochs, splits and validation.
#include "hmcrad/statistics.hpp"

#include <immintrin.h>

#include <algorithm>
#include <functional>
#include <stdexcept>
#include <string>

#include "hmcrad/random.hpp"

namespace hmcrad {

bool tally_hit_vector_available() { return StreamRng::have_avx2(); }

namespace {

// The row's fields after kHits, in the order tally_hit_avx2 fills them: w, w^2, w phi1, w phi2 per channel.
static_assert(kChannels == 3 && TallyFields::kWeight == 1 && TallyFields::kWeightSq == 4 &&
              TallyFields::kMoment1 == 7 && TallyFields::kMoment2 == 10 && TallyFields::kCount == 13);

// to_fixed of four scaled values y = w 2^32 (0 <= y < 2^52): trunc(y + 0.5), the conversion's
// truncation done by rounding towards zero (exact), and that integer r < 2^52 read from the bits of
// r + 2^52 (exact: the binade's ulp is 1), minus those of 2^52.
__attribute__((target("avx2"))) inline __m256i fixed_unsigned(__m256d y) {
  const __m256d r = _mm256_round_pd(_mm256_add_pd(y, _mm256_set1_pd(0.5)), _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
  const __m256d magic = _mm256_set1_pd(0x1p52);
  return _mm256_sub_epi64(_mm256_castpd_si256(_mm256_add_pd(r, magic)), _mm256_castpd_si256(magic));
}

// round_half_away of four values |y| < 2^51, as the scalar does it: i = trunc(y), fraction y - i (exact),
// i + (fraction >= 0.5) - (fraction <= -0.5), all exact in double since they are integers below 2^52;
// the signed integer then from the bits of r + 1.5 2^52 (in [2^52, 2^53): exact), minus those of 1.5 2^52.
__attribute__((target("avx2"))) inline __m256i fixed_signed(__m256d y) {
  const __m256d i = _mm256_round_pd(y, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
  const __m256d fraction = _mm256_sub_pd(y, i);
  const __m256d one = _mm256_set1_pd(1.0);
  const __m256d up = _mm256_and_pd(_mm256_cmp_pd(fraction, _mm256_set1_pd(0.5), _CMP_GE_OQ), one);
  const __m256d down = _mm256_and_pd(_mm256_cmp_pd(fraction, _mm256_set1_pd(-0.5), _CMP_LE_OQ), one);
  const __m256d r = _mm256_sub_pd(_mm256_add_pd(i, up), down);
  const __m256d magic = _mm256_set1_pd(0x1.8p52);
  return _mm256_sub_epi64(_mm256_castpd_si256(_mm256_add_pd(r, magic)), _mm256_castpd_si256(magic));
}

__attribute__((target("avx2"))) inline void add_fields(std::uint64_t* at, __m256i fields) {
  __m256i* p = reinterpret_cast<__m256i*>(at);
  _mm256_storeu_si256(p, _mm256_add_epi64(_mm256_loadu_si256(p), fields));
}

}  // namespace

// The products are tally_hit's (w w and w phi, then times 2^32: multiplication commutes bit for bit,
// and without FMA in this function's target nothing is contracted). Fields 1-4 are unsigned (w0 w1 w2,
// w0^2), 5-6 unsigned (w1^2, w2^2), 7-12 signed: the middle vector takes each conversion and keeps
// the right one per lane.
__attribute__((target("avx2"))) void tally_hit_avx2(const Hit& hit, const BasisValues& basis, std::uint64_t* row) {
  const double w0 = hit.weight[0], w1 = hit.weight[1], w2 = hit.weight[2], b0 = basis[0], b1 = basis[1];
  const __m256d scale = _mm256_set1_pd(kFixedPointScale);
  const __m256d a = _mm256_mul_pd(_mm256_mul_pd(_mm256_setr_pd(w0, w1, w2, w0), _mm256_setr_pd(1.0, 1.0, 1.0, w0)), scale);
  const __m256d b = _mm256_mul_pd(_mm256_mul_pd(_mm256_setr_pd(w1, w2, w0, w1), _mm256_setr_pd(w1, w2, b0, b0)), scale);
  const __m256d c = _mm256_mul_pd(_mm256_mul_pd(_mm256_setr_pd(w2, w0, w1, w2), _mm256_setr_pd(b0, b1, b1, b1)), scale);
  row[TallyFields::kHits] += 1;
  add_fields(row + 1, fixed_unsigned(a));
  add_fields(row + 5, _mm256_blend_epi32(fixed_unsigned(b), fixed_signed(b), 0xF0));
  add_fields(row + 9, fixed_signed(c));
}

void EpochTally::reset(std::size_t node_count) {
  // Zeroing only the touched rows pays while they are a small part of the tally (a fifth, to leave
  // room for their scattered cache lines against one streaming clear).
  if (rows_known_ && touched_.size() * 5 < node_count) {
    for (NodeId id : touched_) std::fill_n(row(id), kFields, std::uint64_t(0));
  } else {
    std::fill(data_.begin(), data_.end(), std::uint64_t(0));
  }
  data_.resize(node_count * kFields, 0);  // grows geometrically, keeps its storage when it shrinks
  touched_.clear();
  rows_known_ = true;
}

void EpochTally::add_row(NodeId id, const std::uint64_t* fields) {
  std::uint64_t* r = row(id);
  if (rows_known_ && r[TallyFields::kHits] == 0 && fields[TallyFields::kHits] != 0) touched_.push_back(id);
  for (int f = 0; f < kFields; ++f) r[f] += fields[f];
}

void EpochTally::merge(const EpochTally& other) {
  if (other.data_.size() != data_.size()) throw std::logic_error("EpochTally::merge: different structures");
  if (!other.rows_known_) {
    for (std::size_t i = 0; i < data_.size(); ++i) data_[i] += other.data_[i];
    rows_known_ = false;
    return;
  }
  for (NodeId id : other.touched_) add_row(id, other.row(id));
}

std::vector<NodeId> EpochTally::touched() const {
  std::vector<NodeId> out;
  // Sorting the list pays while it is short; a scan of the hit column beats sorting a long one.
  if (rows_known_ && touched_.size() * 16 < node_count()) {
    out = touched_;
    std::sort(out.begin(), out.end());
    return out;
  }
  const auto nodes = static_cast<NodeId>(node_count());
  for (NodeId id = 0; id < nodes; ++id)
    if (row(id)[TallyFields::kHits] != 0) out.push_back(id);
  return out;
}

std::vector<std::uint64_t> EpochTally::pack(const std::vector<NodeId>& ids) const {
  std::vector<std::uint64_t> out;
  out.reserve(ids.size() * (kFields + 1));
  for (NodeId id : ids) {
    out.push_back(static_cast<std::uint64_t>(id));
    out.insert(out.end(), row(id), row(id) + kFields);
  }
  return out;
}

void EpochTally::add_packed(std::span<const std::uint64_t> records) {
  if (records.size() % (kFields + 1) != 0) throw std::logic_error("EpochTally::add_packed: partial record");
  for (std::size_t at = 0; at < records.size(); at += kFields + 1) {
    const std::uint64_t id = records[at];
    if (id >= node_count()) throw std::logic_error("EpochTally::add_packed: node " + std::to_string(id) + " out of range");
    add_row(static_cast<NodeId>(id), &records[at + 1]);
  }
}

void NodeStatistics::resize(std::size_t nodes) {
  hits.resize(nodes, 0);
  weight.resize(nodes);
  weight_sq.resize(nodes);
  moment1.resize(nodes);
  moment2.resize(nodes);
  preview_base.resize(nodes, 0);
  next_stage.resize(nodes, 0);
}

void NodeStatistics::reserve(std::size_t nodes) {
  hits.reserve(nodes);
  weight.reserve(nodes);
  weight_sq.reserve(nodes);
  moment1.reserve(nodes);
  moment2.reserve(nodes);
  preview_base.reserve(nodes);
  next_stage.reserve(nodes);
}

void NodeStatistics::add(const Forest& forest, NodeId id, std::uint64_t h, const Rgb& w, const Rgb& w2,
                         const Rgb& m1, const Rgb& m2) {
  Rgb m[kBasis] = {m1, m2};
  for (;;) {
    hits[id] += h;
    weight[id] += w;
    weight_sq[id] += w2;
    moment1[id] += m[0];
    moment2[id] += m[1];
    const NodeId parent = forest.parent(id);
    if (parent == kNoNode) return;
    const ChildBasisMap map = child_basis_map(forest.cell(parent), int(id - forest.first_child(parent)));
    const Rgb child[kBasis] = {m[0], m[1]};
    for (int k = 0; k < kBasis; ++k) m[k] = w * map.offset[k] + child[0] * map.scale[k][0] + child[1] * map.scale[k][1];
    id = parent;
  }
}

void NodeStatistics::add(const Forest& forest, const EpochTally& tally) { add(forest, tally, tally.touched()); }

namespace {

// One node's share of an epoch: its own tally row plus what its descendants' rows added to it. The
// counts and weights stay exact integers (fixed point) on the way up; the moments change basis at
// each level, so they travel as doubles.
struct EpochSum {
  std::uint64_t hits = 0;
  std::uint64_t weight[kChannels] = {}, weight_sq[kChannels] = {};
  Rgb moment[kBasis];
};

// Kept from epoch to epoch (fresh pages cost a page fault each, see keep_freed_memory, and a fault in
// this VM costs about 15 us). The sums are held for an epoch's ancestors only, in the order they were
// found, and a node finds its own through `slot`: 4 bytes per node of the forest instead of a whole
// EpochSum (104 bytes), which the add used to grow into fresh pages whenever the forest had grown
// (docs/performance.md, "The add's fresh pages"). One per thread: the root adds on one thread, tests
// may not.
struct EpochSums {
  static constexpr std::uint32_t kNone = ~std::uint32_t(0);
  std::vector<EpochSum> sum;        // one per ancestor queued this epoch
  std::vector<std::uint32_t> slot;  // per node: its entry in `sum`, or kNone (not queued)
  std::vector<NodeId> ancestors;    // the queued nodes, sum[i] being ancestors[i]'s
  EpochSum& of(NodeId id) { return sum[slot[id]]; }
};
EpochSums& epoch_sums(std::size_t nodes) {
  thread_local EpochSums sums;
  if (sums.slot.size() < nodes) sums.slot.resize(nodes, EpochSums::kNone);
  return sums;
}

// Adds one node's epoch sum (in fixed point: `hits`, `weight`, `weight_sq`; its moments in its own
// basis) to its statistics and to its parent's epoch sum.
template <class Fixed>
void add_and_pass_up(NodeStatistics& st, const Forest& forest, NodeId id, std::uint64_t h, const Fixed& w_fixed,
                     const Fixed& w2_fixed, const Rgb& m1, const Rgb& m2, EpochSums& sums) {
  Rgb w, w2;
  for (int c = 0; c < kChannels; ++c) {
    w[c] = from_fixed(w_fixed[c]);
    w2[c] = from_fixed(w2_fixed[c]);
  }
  st.hits[id] += h;
  st.weight[id] += w;
  st.weight_sq[id] += w2;
  st.moment1[id] += m1;
  st.moment2[id] += m2;
  const NodeId parent = forest.parent(id);
  if (parent == kNoNode) return;
  EpochSum& up = sums.of(parent);
  up.hits += h;
  for (int c = 0; c < kChannels; ++c) {
    up.weight[c] += w_fixed[c];
    up.weight_sq[c] += w2_fixed[c];
  }
  // The child's moments in the parent's basis (as in add(forest, id, ...) above).
  const ChildBasisMap map = child_basis_map(forest.cell(parent), int(id - forest.first_child(parent)));
  for (int k = 0; k < kBasis; ++k) up.moment[k] += w * map.offset[k] + m1 * map.scale[k][0] + m2 * map.scale[k][1];
}

}  // namespace

void NodeStatistics::add(const Forest& forest, const EpochTally& tally, const std::vector<NodeId>& touched) {
  // Adding each row to every ancestor in turn costs rows x depth, and most of it goes to the same few
  // ancestors again and again. Instead each node's epoch sum is completed before its parent's, and
  // added once. The tallied rows are deepest nodes: their sums are their rows. Their ancestors are
  // visited in descending id order, which completes every child before its parent (a child's id is
  // larger than its parent's: Forest checks first_child > id). The cost is the rows and their
  // ancestors, not rows x depth.
  EpochSums& sums = epoch_sums(forest.size());
  std::vector<NodeId>& ancestors = sums.ancestors;
  for (NodeId id : touched) {
    const std::uint64_t* f = tally.row(id);
    if (f[TallyFields::kHits] == 0) continue;
    // The ancestors not queued yet, each given its sum (the walk stops at the first one already queued).
    for (NodeId a = forest.parent(id); a != kNoNode && sums.slot[a] == EpochSums::kNone; a = forest.parent(a)) {
      sums.slot[a] = std::uint32_t(sums.sum.size());
      sums.sum.emplace_back();
      ancestors.push_back(a);
    }
    Rgb m1, m2;
    for (int c = 0; c < kChannels; ++c) {
      m1[c] = from_fixed_signed(f[TallyFields::kMoment1 + c]);
      m2[c] = from_fixed_signed(f[TallyFields::kMoment2 + c]);
    }
    add_and_pass_up(*this, forest, id, f[TallyFields::kHits], f + TallyFields::kWeight, f + TallyFields::kWeightSq,
                    m1, m2, sums);
  }
  const auto visit = [&](NodeId id) {
    const EpochSum& s = sums.of(id);
    add_and_pass_up(*this, forest, id, s.hits, s.weight, s.weight_sq, s.moment[0], s.moment[1], sums);
  };
  // Sorting the list pays while it is short; a scan of the slots beats sorting a long one.
  if (ancestors.size() * 16 < forest.size()) {
    std::sort(ancestors.begin(), ancestors.end(), std::greater<NodeId>());
    for (NodeId id : ancestors) visit(id);
  } else {
    for (auto id = static_cast<NodeId>(forest.size()); id-- > 0;)
      if (sums.slot[id] != EpochSums::kNone) visit(id);
  }
  for (NodeId id : ancestors) sums.slot[id] = EpochSums::kNone;
  ancestors.clear();
  sums.sum.clear();  // keeps its storage
}

void NodeStatistics::after_split(const Forest& forest, NodeId id) {
  resize(forest.size());
  const NodeId first = forest.first_child(id);
  for (NodeId child = first; child < first + 4; ++child) {
    preview_base[child] = hits[child];
    next_stage[child] = 0;
  }
}

namespace {
[[noreturn]] void corrupt(NodeId id, const std::string& what) {
  throw std::runtime_error("corrupt statistics: node " + std::to_string(id) + ": " + what);
}
}  // namespace

void NodeStatistics::check(const Forest& forest) const {
  const std::size_t n = forest.size();
  if (hits.size() != n || weight.size() != n || weight_sq.size() != n || moment1.size() != n ||
      moment2.size() != n || preview_base.size() != n || next_stage.size() != n)
    throw std::runtime_error("corrupt statistics: " + std::to_string(hits.size()) + " entries for " +
                             std::to_string(n) + " nodes");
  for (NodeId id = 0; id < static_cast<NodeId>(n); ++id) {
    if (preview_base[id] > hits[id]) corrupt(id, "preview_base exceeds hits");
    if (!is_finite(Vec3(weight[id][0], weight[id][1], weight[id][2])) ||
        !is_finite(Vec3(weight_sq[id][0], weight_sq[id][1], weight_sq[id][2])))
      corrupt(id, "non-finite weight");
    if (!is_finite(Vec3(moment1[id][0], moment1[id][1], moment1[id][2])) ||
        !is_finite(Vec3(moment2[id][0], moment2[id][1], moment2[id][2])))
      corrupt(id, "non-finite moment");
    if (!forest.has_children(id)) continue;
    std::uint64_t child_hits = 0;
    for (int c = 0; c < 4; ++c) child_hits += hits[forest.first_child(id) + c];
    if (child_hits != hits[id] - preview_base[id])
      corrupt(id, "children hold " + std::to_string(child_hits) + " hits, expected hits - preview_base = " +
                      std::to_string(hits[id] - preview_base[id]));
  }
}

}  // namespace hmcrad
