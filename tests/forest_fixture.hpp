#pragma once
// What the root holds in the tests that drive a forest by hand: the structure and its statistics,
// added to and split together, as the epoch loop does.
#include <cstdint>
#include <utility>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad::fixtures {

struct Tree {
  Forest f;
  NodeStatistics st;
  explicit Tree(Forest forest) : f(std::move(forest)) { st.resize(f.size()); }
  void add(NodeId id, std::uint64_t hits, const Rgb& w, const Rgb& w2) { st.add(f, id, hits, w, w2); }
  void split(NodeId id, std::uint64_t photon) { hmcrad::split(f, st, id, photon); }
  NodeId root(int p) const { return f.root(p); }
  NodeId first_child(NodeId id) const { return f.first_child(id); }
};

}  // namespace hmcrad::fixtures
