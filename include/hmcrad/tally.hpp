#pragma once
// Routes each hit to the deepest node of the forest containing it (the node Forest::locate finds) and
// counts it in an epoch tally. The tracer is templated on its sink, so record() is inlined into it.
#include <cstdint>

#include "hmcrad/hit.hpp"
#include "hmcrad/quadtree.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad {

// The descent is Forest::locate's (its lookup table, then first_child, 4 bytes a node: for a scene1
// forest of 10^6 photons 76 kB, which stays in cache). The forest must not change while the sink is in
// use (splits happen between epochs); several sinks, one per thread, may read one forest at once.
class TallySink : public HitSink {
 public:
  TallySink(const Forest& forest, EpochTally& tally) : forest_(forest), tally_(tally) {}
  void record(const Hit& hit) override {
    BasisValues basis;
    tally_.record(locate(hit, basis), hit, basis);
  }
  // record() in two steps, for the tracer (see UniformGrid::prepare): the node (and the hit's basis
  // values in it), its tally row loading.
  // The step before prepare(), a turn ahead of it in the tracer: starts loading the lookup entry the
  // descent will start from.
  void prefetch(const Hit& hit) const { forest_.prefetch_lookup(hit.patch, hit.s, hit.t); }
  struct Prepared {
    NodeId id;
    BasisValues basis;
  };
  Prepared prepare(const Hit& hit) {
    Prepared p;
    p.id = locate(hit, p.basis);
    tally_.prefetch(p.id);
    return p;
  }
  void commit(const Prepared& p, const Hit& hit) { tally_.record(p.id, hit, p.basis); }

  NodeId locate(int patch, double s, double t) const { return forest_.locate(patch, s, t); }

 private:
  // The node, and the hit's own coordinates in it turned into the node's linear basis.
  NodeId locate(const Hit& hit, BasisValues& basis) const {
    std::array<double, 2> local;
    const NodeId id = forest_.locate(hit.patch, hit.s, hit.t, &local);
    basis = linear_basis(forest_.root_cell(hit.patch) != Cell::square, local[0], local[1]);
    return id;
  }

  const Forest& forest_;
  EpochTally& tally_;
};

}  // namespace hmcrad
