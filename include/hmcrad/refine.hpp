#pragma once
// Subdivision criteria (paper sections 2-4 and one beyond it) and the multistage table.
//
//  count         Tobler et al.: a preview child's share of the node's hits against its share of area.
//  multichannel  the same test on the received weight of each channel R, G, B; any channel splits.
//  variance      a child differs when its estimate is more than k standard errors from the node's,
//                standard errors from per-channel sums of squared weights, k = 1/sqrt(confidence).
//                Also (without +linear) where the node's own linear fit and an edge neighbour's differ
//                at their shared edge by more than sqrt(2) k (an edge on or near the leaves' boundary).
//                With +multistage, also at 75 and 150 hits, before the table, previews alone at 1.5 k
//                (a step inside a leaf with fewer hits than the table's first stage).
//  +multistage   test at each stage of a table (hits, threshold) in order instead of only (4800, 6%).
//  +linear       (with variance) linear elements: a leaf carries the linear fit of its moments where the
//                predicted gain exceeds the noise (raise_order), and a node splits when its previews
//                differ by more than k standard errors from what the node's own linear fit predicts
//                for them (docs/criteria.md, "Linear elements").
//  +curvature    (with variance, not +linear; opt-in) also split where the cubic of the node's
//                grandparent says the display's interpolation across the node is biased by curvature:
//                beyond k of its standard deviations and 0.4% of the light (a smooth peak, whose
//                previews show nothing; docs/criteria.md, "Curvature").
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad {

enum class Measure { count, multichannel, variance };

struct Criterion {
  Measure measure = Measure::count;
  std::vector<Stage> stages;  // tried in order of increasing hits
  double k = 0;               // variance: standard errors that make a child differ
  bool retest = true;         // after the last stage, test again at each multiple of its hits
  bool linear = false;        // +linear: test previews against the node's linear fit
  double neighbour_k = 0;     // variance: also split where the node's own linear fit and an edge
                              // neighbour's differ at their shared edge by more than this many
                              // standard deviations (0 = no neighbour test)
  std::size_t step_stages = 0;  // variance+multistage: the first step_stages stages (prepended below
  double step_k = 0;            // the configured table) test the previews alone, at this stricter k:
                                // a step inside a leaf too dim to reach the table's first stage
                                // (docs/criteria.md, "Steps inside a leaf")
  double curvature_k = 0;       // +curvature: also split where the display's interpolation across the
  double curvature_bias = 0;    // node is biased by curvature beyond this many standard deviations
                                // and this fraction of the light (0 = no curvature test;
                                // docs/criteria.md, "Curvature")
};

// Whether a method name (as stored in a result) asks for linear elements ("+linear").
bool has_linear_elements(const std::string& method);

// Raise the order of leaf `id` from constant to linear? The fit's coefficients c_k = m_k / (W <phi_k^2>)
// (relative to the mean) are unbiased; keeping them removes the squared bias m_k^2 / <phi_k^2> per
// channel and adds their noise Var m_k / <phi_k^2> ~ V, where V = sum w^2 (Var m_k = sum w^2 <phi_k^2>
// up to the moments' squared means, which are second order). Since E[m^2] = m^2 + Var m, the predicted
// gain is m^2 / <phi^2> - 2 V, summed over both functions and the channels; raise where it is positive.
// `photons`: since the node's start; a node with none stays constant.
bool raise_order(const Forest& forest, const NodeStatistics& statistics, NodeId id, double photons);

// The paper's Table 1 followed by the original stage: (300,33%) (600,22%) (1200,16%) (2400,11%) (4800,6%).
std::vector<Stage> paper_stages();
// Tobler et al.'s single stage: (4800, 6%).
std::vector<Stage> single_stage();
// Thresholds from Chebyshev's inequality at confidence c: a child's share of a uniformly lit node's n
// hits has relative standard deviation sigma = sqrt(3/n), so threshold = sigma / sqrt(c).
std::vector<Stage> chebyshev_stages(double confidence, const std::vector<std::uint64_t>& hits);

// "count", "multichannel", "variance", each optionally "+multistage"; "variance" also "+linear" or
// "+curvature" (the parts in any order). Throws InputError naming the
// accepted values. ("uniform" is not a criterion: the run handles it.)
Criterion parse_criterion(const std::string& method, const RunSettings& settings);

struct RefineReport {
  std::uint64_t tests = 0;            // stage tests made
  std::uint64_t splits = 0;
  std::uint64_t refused_depth = 0;    // due at a stage, but at the depth limit: no previews to test
  std::uint64_t refused_nodes = 0;    // would have split but the node limit was reached
  void merge(const RefineReport& o);
};

// The depth each patch's current layer starts at (min_depth in the scene's [run]): the largest patch
// starts at min_depth, and every other patch at the depth whose cells come closest in area (by ratio)
// to the largest patch's starting cells, never deeper than min_depth. So a 0.5 m box face starts as
// one cell where a 20 m floor starts as 16 (docs/triangle-elements.md, "Start depth").
std::vector<int> start_depths(const std::vector<double>& patch_areas, int min_depth);

// Does current node `id` differ from its preview children enough to split, at this stage?
bool differs(const Forest& forest, const NodeStatistics& statistics, NodeId id, const Criterion& criterion,
             const Stage& stage, std::uint64_t photon_now);

// Test every current node whose hits since its previews were created reached its next stage (the
// highest stage reached is the one tested), record the next stage of each node tested, and return
// the nodes to split, in id order. Does not split: the caller applies the list (on every rank) with
// Forest::split, and on the root NodeStatistics::after_split.
std::vector<NodeId> decide_splits(const Forest& forest, NodeStatistics& statistics, const Criterion& criterion,
                                  std::uint64_t photon_now, std::uint64_t max_nodes, RefineReport& report);
// The same, visiting only `candidates` (ascending ids): a node whose hits did not change since it was
// last looked at is not due, so the current nodes an epoch's hits reached (touched_current) are
// the only ones worth visiting, and the result is the same as visiting every node.
std::vector<NodeId> decide_splits(const Forest& forest, NodeStatistics& statistics, const Criterion& criterion,
                                  std::uint64_t photon_now, std::uint64_t max_nodes, RefineReport& report,
                                  const std::vector<NodeId>& candidates);
// The current nodes whose hits the tallied nodes `touched` (deepest nodes: previews, or current
// leaves at the depth limit) changed: each one itself if current, else its parent if current. Ascending.
std::vector<NodeId> touched_current(const Forest& forest, const std::vector<NodeId>& touched);

}  // namespace hmcrad
