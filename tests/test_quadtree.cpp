// The forest: layouts, lookup, tallies, splits, and the invariants that must survive any sequence of
// splits (current layer tiles each patch, hits add up, ids are stable), plus validation of stored nodes.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/statistics.hpp"
#include "forest_fixture.hpp"

namespace hmcrad {
namespace {

// The cell of depth `depth` that holds coordinate x, as locate's convention has it: a point on a cell
// boundary belongs to the higher cell, and x == 1 to the last one.
std::uint32_t cell_of(double x, int depth) {
  const std::uint32_t cells = 1u << depth;
  const auto i = static_cast<std::uint32_t>(std::floor(x * double(cells)));
  return i < cells ? i : cells - 1;
}

using fixtures::Tree;

bool holds(const Node& n, int patch, double s, double t) {
  return n.patch == patch && cell_of(s, n.depth) == n.ix && cell_of(t, n.depth) == n.iy;
}

TEST(Forest, AdaptiveStartsWithCurrentRootsAndFourPreviews) {
  const Forest f = Forest::adaptive(3, 4);
  ASSERT_EQ(f.patch_count(), 3);
  ASSERT_EQ(f.size(), 3u * 5u);
  EXPECT_EQ(f.max_depth(), 4);
  for (int p = 0; p < 3; ++p) {
    const Node& root = f.node(f.root(p));
    EXPECT_EQ(root.role, Role::current);
    EXPECT_EQ(root.depth, 0);
    EXPECT_EQ(root.patch, p);
    EXPECT_EQ(root.parent, kNoNode);
    ASSERT_TRUE(root.has_children());
    for (int c = 0; c < 4; ++c) {
      const Node& ch = f.node(root.first_child + c);
      EXPECT_EQ(ch.role, Role::preview);
      EXPECT_EQ(ch.parent, f.root(p));
      EXPECT_EQ(ch.depth, 1);
      EXPECT_EQ(ch.ix, std::uint32_t(c & 1));
      EXPECT_EQ(ch.iy, std::uint32_t(c >> 1));
      EXPECT_EQ(ch.start_photon, 0u);
      EXPECT_FALSE(ch.has_children());
    }
  }
  EXPECT_EQ(f.current_nodes(), (std::vector<NodeId>{f.root(0), f.root(1), f.root(2)}));
  EXPECT_EQ(f.nodes_per_depth(), (std::vector<std::uint64_t>{3, 12, 0, 0, 0}));
}

TEST(Forest, AdaptiveAtDepthZeroHasNoPreviews) {
  const Forest f = Forest::adaptive(2, 0);
  EXPECT_EQ(f.size(), 2u);
  EXPECT_FALSE(f.node(f.root(0)).has_children());
  EXPECT_EQ(f.split_cost(f.root(0)), 0u);
}

TEST(Forest, RejectsDepthsOutsideTheRepresentableRange) {
  EXPECT_THROW(Forest::adaptive(1, -1), std::invalid_argument);
  EXPECT_THROW(Forest::adaptive(1, kMaxTreeDepth + 1), std::invalid_argument);
  EXPECT_THROW(Forest::uniform(1, kMaxTreeDepth + 1), std::invalid_argument);
}

TEST(Forest, UniformIsAFullGridWithoutPreviews) {
  const int depth = 3;
  const Forest f = Forest::uniform(2, depth);
  const std::size_t per_patch = (std::size_t(1) << (2 * (depth + 1))) / 3;  // (4^(d+1) - 1) / 3
  ASSERT_EQ(f.size(), 2 * per_patch);
  EXPECT_EQ(f.max_depth(), depth);
  const std::vector<NodeId> current = f.current_nodes();
  ASSERT_EQ(current.size(), 2u * 64u);
  EXPECT_EQ(f.current_count(), current.size());
  for (NodeId id : current) {
    EXPECT_EQ(f.node(id).depth, depth);
    EXPECT_FALSE(f.node(id).has_children());
    EXPECT_EQ(f.split_cost(id), 0u);
    EXPECT_THROW(Forest(f).split(id, 0), std::logic_error);
  }
  for (const Node& n : f.nodes()) {
    EXPECT_NE(n.role, Role::preview);
    if (n.depth < depth) {
      EXPECT_EQ(n.role, Role::interior);
    }
  }
  EXPECT_EQ(f.nodes_per_depth(), (std::vector<std::uint64_t>{2, 8, 32, 128}));
  // Every cell is reached by locate, and the cell is the one holding the point.
  for (std::uint32_t iy = 0; iy < 8; ++iy)
    for (std::uint32_t ix = 0; ix < 8; ++ix) {
      const Node& n = f.node(f.locate(1, (ix + 0.5) / 8, (iy + 0.5) / 8));
      EXPECT_EQ(n.patch, 1);
      EXPECT_EQ(n.ix, ix);
      EXPECT_EQ(n.iy, iy);
    }
}

TEST(Forest, LocateFollowsTheChildConventionAndClamps) {
  const Forest f = Forest::adaptive(1, 3);
  const NodeId first = f.node(f.root(0)).first_child;
  EXPECT_EQ(f.locate(0, 0.1, 0.1), first + 0);
  EXPECT_EQ(f.locate(0, 0.9, 0.1), first + 1);
  EXPECT_EQ(f.locate(0, 0.1, 0.9), first + 2);
  EXPECT_EQ(f.locate(0, 0.9, 0.9), first + 3);
  // On a midline the point goes high; s == 1 and t == 1 land in the last cell.
  EXPECT_EQ(f.locate(0, 0.5, 0.5), first + 3);
  EXPECT_EQ(f.locate(0, 1.0, 0.0), first + 1);
  EXPECT_EQ(f.locate(0, 1.0, 1.0), first + 3);
  EXPECT_EQ(f.locate(0, 0.0, 0.0), first + 0);
  // Out-of-range coordinates are clamped (NaN to 0).
  EXPECT_EQ(f.locate(0, -3.0, 7.0), first + 2);
  EXPECT_EQ(f.locate(0, std::numeric_limits<double>::quiet_NaN(), 2.0), first + 2);
}

TEST(Statistics, AddCountsAtTheNodeAndEveryAncestor) {
  Tree t(Forest::adaptive(1, 3));
  t.split(t.f.root(0), 10);
  const NodeId leaf = t.f.locate(0, 0.8, 0.3);
  ASSERT_EQ(t.f.node(leaf).depth, 2);
  t.add(leaf, 3, Rgb(1, 2, 3), Rgb(1, 4, 9));
  for (NodeId id = leaf; id != kNoNode; id = t.f.node(id).parent) {
    EXPECT_EQ(t.st.hits[id], 3u);
    EXPECT_EQ(t.st.weight[id], Rgb(1, 2, 3));
    EXPECT_EQ(t.st.weight_sq[id], Rgb(1, 4, 9));
  }
  const NodeId other = t.f.locate(0, 0.1, 0.1);
  EXPECT_EQ(t.st.hits[other], 0u);
}

TEST(Forest, SplitPromotesPreviewsAndAppendsNewOnes) {
  Tree t(Forest::adaptive(2, 3));
  const Forest& f = t.f;
  const NodeId root = f.root(1);
  const NodeId first = f.node(root).first_child;
  for (int c = 0; c < 4; ++c) t.add(first + c, std::uint64_t(c + 1), Rgb(c, 0, 0), Rgb(c * c, 0, 0));
  const std::size_t before = f.size();
  ASSERT_EQ(f.split_cost(root), 16u);
  t.split(root, 1234);
  ASSERT_EQ(t.st.size(), f.size());
  ASSERT_EQ(f.size(), before + 16);
  EXPECT_EQ(f.node(root).role, Role::interior);
  for (int c = 0; c < 4; ++c) {
    const Node ch = f.node(first + c);
    EXPECT_EQ(ch.role, Role::current);
    EXPECT_EQ(t.st.hits[first + c], std::uint64_t(c + 1));  // kept what it collected as a preview
    EXPECT_EQ(t.st.weight[first + c], Rgb(c, 0, 0));
    EXPECT_EQ(ch.start_photon, 0u);
    EXPECT_EQ(t.st.preview_base[first + c], t.st.hits[first + c]);
    EXPECT_EQ(t.st.next_stage[first + c], 0u);
    // Children get their previews in child order, densely after the old nodes.
    EXPECT_EQ(ch.first_child, NodeId(before) + 4 * c);
    for (int g = 0; g < 4; ++g) {
      const Node& pv = f.node(ch.first_child + g);
      EXPECT_EQ(pv.role, Role::preview);
      EXPECT_EQ(pv.parent, first + c);
      EXPECT_EQ(pv.start_photon, 1234u);
      EXPECT_EQ(t.st.hits[ch.first_child + g], 0u);
    }
  }
  EXPECT_THROW(t.split(root, 2000), std::logic_error);                       // no longer current
  EXPECT_THROW(t.split(f.node(first).first_child, 2000), std::logic_error);  // a preview
  EXPECT_THROW(t.split(NodeId(f.size()), 2000), std::logic_error);
}

// Room reserved up front (run() reserves for max_nodes): splits append into it without moving any
// array, and build the same forest and statistics as arrays that grow on their own.
TEST(Forest, ReservedRoomKeepsTheArraysInPlaceAndChangesNoNode) {
  Tree grown(Forest::adaptive(3, 5)), roomy(Forest::adaptive(3, 5));
  roomy.f.reserve(4096);
  roomy.st.reserve(4096);
  const NodeId* children = roomy.f.first_children().data();
  const std::uint64_t* hits = roomy.st.hits.data();
  const Rgb* moments = roomy.st.moment2.data();
  for (std::uint64_t photon = 1; grown.f.size() + 16 <= 4096; ++photon) {
    std::vector<NodeId> current = grown.f.current_nodes();
    std::erase_if(current, [&](NodeId id) { return grown.f.split_cost(id) == 0; });
    ASSERT_FALSE(current.empty());
    const NodeId id = current[photon * 7 % current.size()];  // scattered over the patches and depths
    grown.add(grown.f.first_child(id), photon, Rgb(1, 2, 3), Rgb(1, 4, 9));
    roomy.add(roomy.f.first_child(id), photon, Rgb(1, 2, 3), Rgb(1, 4, 9));
    grown.split(id, photon);
    roomy.split(id, photon);
  }
  EXPECT_GT(roomy.f.size(), 4000u);
  EXPECT_EQ(roomy.f.first_children().data(), children);
  EXPECT_EQ(roomy.st.hits.data(), hits);
  EXPECT_EQ(roomy.st.moment2.data(), moments);
  EXPECT_EQ(roomy.f.nodes(), grown.f.nodes());
  EXPECT_EQ(roomy.st.hits, grown.st.hits);
  EXPECT_EQ(roomy.st.weight, grown.st.weight);
  EXPECT_EQ(roomy.st.preview_base, grown.st.preview_base);
}

TEST(Forest, SplitStopsCreatingPreviewsAtTheDepthLimit) {
  Forest f = Forest::adaptive(1, 2);
  f.split(f.root(0), 5);
  const NodeId a = f.locate(0, 0.3, 0.3);  // a depth-2 preview under a depth-1 current node
  const NodeId parent = f.node(a).parent;
  EXPECT_EQ(f.split_cost(parent), 0u);
  const std::size_t before = f.size();
  f.split(parent, 6);
  EXPECT_EQ(f.size(), before);
  EXPECT_EQ(f.node(a).role, Role::current);
  EXPECT_FALSE(f.node(a).has_children());
  EXPECT_THROW(f.split(a, 7), std::logic_error);
}

// ---- random sequences of hits and splits ----------------------------------------------------------

struct LoggedHit {
  int patch;
  double s, t;
  std::uint64_t photon;
  Rgb weight;
};

// Invariants cheap enough to check after every step.
void check_structure(const Forest& f, const NodeStatistics* st = nullptr) {
  std::vector<double> area(std::size_t(f.patch_count()), 0.0);
  for (NodeId id = 0; id < NodeId(f.size()); ++id) {
    const Node& n = f.node(id);
    if (n.role == Role::current) {
      area[n.patch] += n.area_fraction();
      if (n.depth < f.max_depth()) {
        ASSERT_TRUE(n.has_children()) << "current node " << id << " below the depth limit lacks previews";
        for (int c = 0; c < 4; ++c) ASSERT_EQ(f.node(n.first_child + c).role, Role::preview);
      } else {
        ASSERT_FALSE(n.has_children());
      }
    }
    if (st && n.has_children()) {
      std::uint64_t sum = 0;
      for (int c = 0; c < 4; ++c) sum += st->hits[n.first_child + c];
      ASSERT_EQ(sum, st->hits[id] - st->preview_base[id]) << "node " << id;
    }
  }
  // Area fractions are dyadic and the depth small, so the sums are exact.
  for (double a : area) ASSERT_EQ(a, 1.0);
}

// Each point of the patch lies inside exactly one current node (no overlaps, no gaps).
void check_tiling(const Forest& f, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::vector<NodeId> current = f.current_nodes();
  EXPECT_EQ(f.current_count(), current.size());
  for (int k = 0; k < 64; ++k) {
    const int patch = int(rng() % std::uint64_t(f.patch_count()));
    const double s = u(rng), t = u(rng);
    int inside = 0;
    for (NodeId id : current) inside += holds(f.node(id), patch, s, t) ? 1 : 0;
    ASSERT_EQ(inside, 1) << "point (" << s << ", " << t << ") on patch " << patch;
  }
}

// A node has seen exactly the logged hits inside it since it was created.
void check_against_log(const Forest& f, const NodeStatistics& st, const std::vector<LoggedHit>& log) {
  for (NodeId id = 0; id < NodeId(f.size()); ++id) {
    const Node& n = f.node(id);
    std::uint64_t hits = 0;
    Rgb weight;
    for (const LoggedHit& h : log)
      if (h.photon >= n.start_photon && holds(n, h.patch, h.s, h.t)) {
        ++hits;
        weight += h.weight;
      }
    ASSERT_EQ(hits, st.hits[id]) << "node " << id;
    for (int c = 0; c < kChannels; ++c) ASSERT_NEAR(weight[c], st.weight[id][c], 1e-9 * (1 + weight[c]));
  }
}

// The fields a split may change are the split node's role and its children's role, first_child,
// preview_base and next_stage. Everything else of every existing node stays, ids included; new
// nodes start with empty statistics.
void check_split_changes_only(const std::vector<Node>& before, const NodeStatistics& st_before, const Tree& after,
                              NodeId split) {
  for (NodeId id = 0; id < NodeId(before.size()); ++id) {
    Node expect = before[id];
    const Node got = after.f.node(id);
    std::uint64_t expect_base = st_before.preview_base[id], expect_stage = st_before.next_stage[id];
    if (id == split) expect.role = Role::interior;
    if (expect.parent == split) {
      expect.role = Role::current;
      expect.first_child = got.first_child;
      expect_base = st_before.hits[id];
      expect_stage = 0;
    }
    ASSERT_EQ(expect, got) << "node " << id << " changed by splitting " << split;
    ASSERT_EQ(after.st.hits[id], st_before.hits[id]) << "node " << id;
    ASSERT_EQ(after.st.weight[id], st_before.weight[id]) << "node " << id;
    ASSERT_EQ(after.st.preview_base[id], expect_base) << "node " << id;
    ASSERT_EQ(after.st.next_stage[id], expect_stage) << "node " << id;
  }
  for (std::size_t id = before.size(); id < after.f.size(); ++id) ASSERT_EQ(after.st.hits[id], 0u);
}

class RandomSplits : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(RandomSplits, KeepEveryInvariant) {
  constexpr int kPatches = 3, kMaxDepth = 5, kSteps = 20;
  std::mt19937_64 rng(GetParam());
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Coordinates sometimes fall exactly on cell boundaries, to exercise locate's tie rule.
  const auto coordinate = [&] {
    if (rng() % 8 == 0) return double(rng() % 33) / 32.0;
    return u(rng);
  };
  Tree t(Forest::adaptive(kPatches, kMaxDepth));
  const Forest& f = t.f;
  std::vector<LoggedHit> log;
  std::uint64_t photon = 0;
  for (int step = 0; step < kSteps; ++step) {
    const std::uint64_t batch = 20 + rng() % 200;
    for (std::uint64_t b = 0; b < batch; ++b, ++photon) {
      LoggedHit h{int(rng() % kPatches), coordinate(), coordinate(), photon, Rgb(u(rng), u(rng), u(rng))};
      const NodeId id = f.locate(h.patch, h.s, h.t);
      ASSERT_FALSE(f.node(id).has_children());
      ASSERT_TRUE(holds(f.node(id), h.patch, h.s, h.t));
      t.add(id, 1, h.weight, h.weight * h.weight);
      log.push_back(h);
    }
    std::vector<NodeId> candidates;
    for (NodeId id : f.current_nodes())
      if (f.node(id).has_children()) candidates.push_back(id);
    const std::uint64_t splits = candidates.empty() ? 0 : rng() % 4;
    for (std::uint64_t k = 0; k < splits && !candidates.empty(); ++k) {
      const std::size_t pick = rng() % candidates.size();
      const NodeId id = candidates[pick];
      candidates.erase(candidates.begin() + std::ptrdiff_t(pick));
      const std::vector<Node> before = f.nodes();
      const NodeStatistics st_before = t.st;
      const std::size_t cost = f.split_cost(id);
      t.split(id, photon);
      ASSERT_EQ(f.size(), before.size() + cost);
      check_split_changes_only(before, st_before, t, id);
    }
    check_structure(f, &t.st);
    check_tiling(f, rng);
  }
  check_against_log(f, t.st, log);
  EXPECT_NO_THROW(t.st.check(f));

  const Forest copy = Forest::from_nodes(f.nodes(), kPatches, kMaxDepth);
  EXPECT_EQ(copy.nodes(), f.nodes());
  for (int p = 0; p < kPatches; ++p) EXPECT_EQ(copy.root(p), f.root(p));
  for (int k = 0; k < 100; ++k) {
    const int patch = int(rng() % kPatches);
    const double s = coordinate(), t = coordinate();
    EXPECT_EQ(copy.locate(patch, s, t), f.locate(patch, s, t));
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RandomSplits, ::testing::Range<std::uint64_t>(1, 25));

// ---- from_nodes ---------------------------------------------------------------------------------

// A small forest with hits and two levels of splits, used as the victim of corruption.
Tree sample_tree() {
  Tree f(Forest::adaptive(2, 3));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto shower = [&](int count) {
    for (int k = 0; k < count; ++k)
      f.add(f.f.locate(int(rng() % 2), u(rng), u(rng)), 1, Rgb(1, 1, 1), Rgb(1, 1, 1));
  };
  shower(200);
  f.split(f.f.root(0), 200);
  shower(200);
  // Twice more where (0.2, 0.7) falls: the deepest current nodes there reach the depth limit.
  f.split(f.f.node(f.f.locate(0, 0.2, 0.7)).parent, 400);
  shower(200);
  f.split(f.f.node(f.f.locate(0, 0.2, 0.7)).parent, 600);
  shower(200);
  return f;
}

TEST(FromNodes, RoundTripsUniformAndAdaptive) {
  const Forest a = sample_tree().f;
  EXPECT_EQ(Forest::from_nodes(a.nodes(), 2, 3).nodes(), a.nodes());
  const Forest u = Forest::uniform(3, 2);
  EXPECT_EQ(Forest::from_nodes(u.nodes(), 3, 2).nodes(), u.nodes());
  EXPECT_EQ(Forest::from_nodes({}, 0, 4).size(), 0u);
}

TEST(FromNodes, RejectsCorruptedArrays) {
  const Tree t = sample_tree();
  const std::vector<Node> good = t.f.nodes();
  ASSERT_NO_THROW(Forest::from_nodes(good, 2, 3));

  // Pick representative nodes of each role.
  NodeId interior = kNoNode, current_with_previews = kNoNode, current_leaf = kNoNode, preview = kNoNode;
  for (NodeId id = 0; id < NodeId(good.size()); ++id) {
    const Node& n = good[id];
    if (n.role == Role::interior && interior == kNoNode) interior = id;
    if (n.role == Role::current && n.has_children() && n.depth > 0 && current_with_previews == kNoNode)
      current_with_previews = id;
    if (n.role == Role::current && !n.has_children() && current_leaf == kNoNode) current_leaf = id;
    if (n.role == Role::preview && t.st.hits[id] > 0 && preview == kNoNode) preview = id;
  }
  ASSERT_NE(interior, kNoNode);
  ASSERT_NE(current_with_previews, kNoNode);
  ASSERT_NE(current_leaf, kNoNode);  // depth 3 == max_depth after the second split
  ASSERT_NE(preview, kNoNode);

  const std::vector<std::pair<std::string, std::function<void(std::vector<Node>&)>>> corruptions = {
      {"wrong parent", [&](auto& n) { n[preview].parent = interior; }},
      {"depth off by one", [&](auto& n) { n[preview].depth += 1; }},
      {"ix out of range", [&](auto& n) { n[preview].ix = 1u << n[preview].depth; }},
      {"quadrant swapped", [&](auto& n) { n[preview].ix ^= 1u; }},
      {"patch out of range", [&](auto& n) { n[preview].patch = 2; }},
      {"patch of another tree", [&](auto& n) { n[preview].patch = 1 - n[preview].patch; }},
      {"current made preview", [&](auto& n) { n[current_with_previews].role = Role::preview; }},
      {"preview made current", [&](auto& n) { n[preview].role = Role::current; }},
      {"interior made current", [&](auto& n) { n[interior].role = Role::current; }},
      {"invalid role", [&](auto& n) { n[preview].role = static_cast<Role>(7); }},
      {"previews dropped", [&](auto& n) { n[current_with_previews].first_child = kNoNode; }},
      {"first_child out of range", [&](auto& n) { n[current_leaf].first_child = NodeId(n.size()); }},
      {"start_photon differs between siblings", [&](auto& n) { n[preview].start_photon += 1; }},
      {"a second root", [&](auto& n) { n[preview].parent = kNoNode; }},
      {"truncated", [&](auto& n) { n.resize(n.size() - 4); }},
  };
  for (const auto& [name, corrupt] : corruptions) {
    std::vector<Node> bad = good;
    corrupt(bad);
    EXPECT_THROW(Forest::from_nodes(bad, 2, 3), std::runtime_error) << name;
  }
  EXPECT_THROW(Forest::from_nodes(good, 3, 3), std::runtime_error) << "a patch without a root";
  EXPECT_THROW(Forest::from_nodes(good, 2, 2), std::runtime_error) << "deeper than max_depth";
  EXPECT_THROW(Forest::from_nodes(good, 2, 4), std::runtime_error) << "current leaves below a larger limit";

  // The message names the node and the problem.
  std::vector<Node> bad = good;
  bad[preview].ix ^= 1u;
  try {
    Forest::from_nodes(bad, 2, 3);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("quadrant"), std::string::npos) << e.what();
  }
}

TEST(StatisticsCheck, RejectsCountsThatDisagreeWithTheStructure) {
  const Tree t = sample_tree();
  ASSERT_NO_THROW(t.st.check(t.f));
  NodeId preview = kNoNode, current_leaf = kNoNode;
  for (NodeId id = 0; id < NodeId(t.f.size()); ++id) {
    if (t.f.role(id) == Role::preview && t.st.hits[id] > 0 && preview == kNoNode) preview = id;
    if (t.f.role(id) == Role::current && !t.f.has_children(id) && current_leaf == kNoNode) current_leaf = id;
  }
  ASSERT_NE(preview, kNoNode);
  ASSERT_NE(current_leaf, kNoNode);
  const std::vector<std::pair<std::string, std::function<void(NodeStatistics&)>>> corruptions = {
      {"hits", [&](auto& s) { s.hits[preview] -= 1; }},
      {"preview_base", [&](auto& s) { s.preview_base[current_leaf] = s.hits[current_leaf] + 1; }},
      {"non-finite", [&](auto& s) { s.weight[preview][1] = std::nan(""); }},
      {"entries", [&](auto& s) { s.next_stage.pop_back(); }},
  };
  for (const auto& [what, corrupt] : corruptions) {
    NodeStatistics bad = t.st;
    corrupt(bad);
    try {
      bad.check(t.f);
      ADD_FAILURE() << what << " not detected";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hmcrad

namespace hmcrad {
namespace {

// min_depth: the current layer starts uniformly at that depth, each node gauged by its previews, and
// the structure is the one a sequence of splits at photon 0 would give (so it validates and round-trips).
// Forest::locate starts square patches' descents from its lookup table; the node (and the point's own
// coordinates in it) must be exactly those of the plain descent from the root. Checked on a forest
// grown by uneven random splits to depth 9 (so the tables grow and are rewritten split by split), with
// triangle patches beside the squares, after every split and after from_nodes, at random points, on
// the edges of every cell down to depth 11 and just below them, at 0, 1, outside [0, 1] and NaN.
TEST(Forest, LocateByTheLookupTableFindsTheDescentsNode) {
  constexpr int kMaxDepth = 9;
  const std::vector<Cell> roots{Cell::square, Cell::triangle, Cell::square, Cell::square};
  Forest f = Forest::adaptive(roots, kMaxDepth, {0, 0, 1, 2});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto coordinate = [&] {
    switch (rng() % 6) {
      case 0: {  // a cell edge at some depth, or just below it
        const int depth = int(rng() % 12);
        const double edge = double(rng() % ((1u << depth) + 1)) / double(1u << depth);
        return rng() % 2 ? edge : std::nextafter(edge, -1.0);
      }
      case 1: {
        const double specials[] = {0.0, 1.0, -0.25, 1.5, std::numeric_limits<double>::quiet_NaN(), 1e-300};
        return specials[rng() % 6];
      }
      default: return u(rng);
    }
  };
  const auto check = [&](const Forest& forest, int queries) {
    const NodeId* first_child = forest.first_children().data();
    for (int q = 0; q < queries; ++q) {
      const int patch = int(rng() % roots.size());
      const double s = coordinate(), t = coordinate();
      std::array<double, 2> got_local{}, want_local{};
      const NodeId got = forest.locate(patch, s, t, &got_local);
      const NodeId want = descend(
          forest.root(patch), forest.cell(forest.root(patch)), s, t,
          [first_child](NodeId id) { return first_child[id] != kNoNode; },
          [first_child](NodeId id, int c) { return first_child[id] + NodeId(c); }, &want_local);
      ASSERT_EQ(got, want) << "patch " << patch << " s " << s << " t " << t;
      ASSERT_EQ(got_local, want_local) << "patch " << patch << " s " << s << " t " << t;
      ASSERT_EQ(forest.locate(patch, s, t), want);
      // The table's entry is the found node's ancestor at the table's depth (or the node itself, a
      // leaf above it): an entry left stale by a split would still find the node, only slower.
      NodeId ancestor = want;
      while (forest.depth(ancestor) > forest.lookup_depth(patch)) ancestor = forest.parent(ancestor);
      ASSERT_EQ(forest.lookup_start(patch, s, t), ancestor) << "patch " << patch << " s " << s << " t " << t;
    }
  };
  check(f, 2000);
  // Splits near a few focus points, so some patches grow deep and narrow (small tables) and others
  // broad; the comparison can fail on any entry a split forgets to rewrite.
  const double focus[][2] = {{0.3, 0.7}, {0.5, 0.5}, {0.999, 0.001}};
  for (int step = 0; step < 400; ++step) {
    const int patch = int(rng() % roots.size());
    const auto& point = focus[rng() % 3];
    const double s = rng() % 3 ? point[0] + 0.02 * (u(rng) - 0.5) : u(rng);
    const double t = rng() % 3 ? point[1] + 0.02 * (u(rng) - 0.5) : u(rng);
    const NodeId leaf = f.locate(patch, s, t);
    const NodeId current = f.parent(leaf);
    if (current == kNoNode || f.role(current) != Role::current || !f.has_children(current)) continue;
    f.split(current, 0);
    check(f, 200);
  }
  EXPECT_GT(f.nodes_per_depth()[std::size_t(kMaxDepth)], 0u);  // the splits reached the depth limit
  EXPECT_GE(f.lookup_depth(0), 3);  // and the tables grew: the comparison covers their rewrites
  check(Forest::from_nodes(f.nodes(), int(roots.size()), kMaxDepth), 20000);
  check(Forest::uniform(roots, 6), 5000);
}

TEST(Forest, AdaptiveMinDepthStartsTheCurrentLayerDeeper) {
  for (int min_depth : {1, 2, 3}) {
    const Forest f = Forest::adaptive(2, 8, min_depth);
    const std::vector<NodeId> current = f.current_nodes();
    ASSERT_EQ(current.size(), 2u << (2 * min_depth));
    for (NodeId id : current) {
      EXPECT_EQ(f.node(id).depth, min_depth);
      EXPECT_EQ(f.split_cost(id), 16u);
    }
    check_structure(f);
    std::mt19937_64 rng(7);
    check_tiling(f, rng);
    EXPECT_NO_THROW(Forest::from_nodes(f.nodes(), 2, 8));
  }
  // A limit below the minimum wins: nothing deeper than max_depth is ever made.
  const Forest capped = Forest::adaptive(1, 1, 3);
  for (NodeId id : capped.current_nodes()) EXPECT_EQ(capped.node(id).depth, 1);
}

}  // namespace
}  // namespace hmcrad
