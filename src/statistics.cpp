// Epoch tallies and the root's node statistics: adding epochs, splits and validation.
#include "hmcrad/statistics.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace hmcrad {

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

void EpochTally::add_packed(std::span<const std::uint64_t> records, std::vector<NodeId>& ids) {
  if (records.size() % (kFields + 1) != 0) throw std::logic_error("EpochTally::add_packed: partial record");
  for (std::size_t at = 0; at < records.size(); at += kFields + 1) {
    const std::uint64_t id = records[at];
    if (id >= node_count()) throw std::logic_error("EpochTally::add_packed: node " + std::to_string(id) + " out of range");
    add_row(static_cast<NodeId>(id), &records[at + 1]);
    ids.push_back(static_cast<NodeId>(id));
  }
}

void NodeStatistics::resize(std::size_t nodes) {
  hits.resize(nodes, 0);
  weight.resize(nodes);
  weight_sq.resize(nodes);
  preview_base.resize(nodes, 0);
  next_stage.resize(nodes, 0);
}

void NodeStatistics::add(const Forest& forest, NodeId id, std::uint64_t h, const Rgb& w, const Rgb& w2) {
  for (; id != kNoNode; id = forest.parent(id)) {
    hits[id] += h;
    weight[id] += w;
    weight_sq[id] += w2;
  }
}

void NodeStatistics::add(const Forest& forest, const EpochTally& tally) { add(forest, tally, tally.touched()); }

void NodeStatistics::add(const Forest& forest, const EpochTally& tally, const std::vector<NodeId>& touched) {
  for (NodeId id : touched) {
    const std::uint64_t* f = tally.row(id);
    if (f[TallyFields::kHits] == 0) continue;
    Rgb w, w2;
    for (int c = 0; c < kChannels; ++c) {
      w[c] = from_fixed(f[TallyFields::kWeight + c]);
      w2[c] = from_fixed(f[TallyFields::kWeightSq + c]);
    }
    add(forest, id, f[TallyFields::kHits], w, w2);
  }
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
  if (hits.size() != n || weight.size() != n || weight_sq.size() != n || preview_base.size() != n ||
      next_stage.size() != n)
    throw std::runtime_error("corrupt statistics: " + std::to_string(hits.size()) + " entries for " +
                             std::to_string(n) + " nodes");
  for (NodeId id = 0; id < static_cast<NodeId>(n); ++id) {
    if (preview_base[id] > hits[id]) corrupt(id, "preview_base exceeds hits");
    if (!is_finite(Vec3(weight[id][0], weight[id][1], weight[id][2])) ||
        !is_finite(Vec3(weight_sq[id][0], weight_sq[id][1], weight_sq[id][2])))
      corrupt(id, "non-finite weight");
    if (!forest.has_children(id)) continue;
    std::uint64_t child_hits = 0;
    for (int c = 0; c < 4; ++c) child_hits += hits[forest.first_child(id) + c];
    if (child_hits != hits[id] - preview_base[id])
      corrupt(id, "children hold " + std::to_string(child_hits) + " hits, expected hits - preview_base = " +
                      std::to_string(hits[id] - preview_base[id]));
  }
}

}  // namespace hmcrad
