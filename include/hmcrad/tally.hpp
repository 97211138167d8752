#pragma once
// Routes each hit to the deepest node of the forest containing it (the node Forest::locate finds) and
// counts it in an epoch tally. The tracer is templated on its sink, so record() is inlined into it.
#include <cstdint>

#include "hmcrad/hit.hpp"
#include "hmcrad/quadtree.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad {

// The descent reads only the forest's first_child array (4 bytes a node: for a scene1 forest of 10^6
// photons 76 kB, which stays in cache). The forest must not change while the sink is in use (splits
// happen between epochs); several sinks, one per thread, may read one forest at once.
class TallySink : public HitSink {
 public:
  TallySink(const Forest& forest, EpochTally& tally) : forest_(forest), tally_(tally) {}
  void record(const Hit& hit) override { tally_.record(locate(hit.patch, hit.s, hit.t), hit); }
  // record() in two steps, for the tracer (see UniformGrid::prepare): the node, its tally row loading.
  NodeId prepare(const Hit& hit) {
    const NodeId id = locate(hit.patch, hit.s, hit.t);
    tally_.prefetch(id);
    return id;
  }
  void commit(NodeId id, const Hit& hit) { tally_.record(id, hit); }

  // Forest::locate(patch, s, t), by the same descent (see descend() in quadtree.hpp).
  NodeId locate(int patch, double s, double t) const {
    const NodeId* first_child = forest_.first_children().data();
    const NodeId root = forest_.roots().at(static_cast<std::size_t>(patch));
    return descend(
        root, forest_.cell(root), s, t, [first_child](NodeId id) { return first_child[id] != kNoNode; },
        [first_child](NodeId id, int c) { return first_child[id] + NodeId(c); });
  }

 private:
  const Forest& forest_;
  EpochTally& tally_;
};

}  // namespace hmcrad
