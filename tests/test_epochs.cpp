// The automatic epochs (run_state.cpp, epoch_end): where they end, and that the size rule depends only
// on what every rank and every resumed run sees alike.
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "hmcrad/run_state.hpp"

namespace hmcrad {
namespace {

// A forest of many patches, as the 2006-patch scene has (5 nodes a patch: the root and its previews).
Forest many_patches() { return Forest::adaptive(3000, 6); }

// Splits the first `n` current nodes that have previews, at photon `now`: a stand-in for a decision.
void split_some(Forest& forest, std::size_t n, std::uint64_t now) {
  for (NodeId id : forest.current_nodes()) {
    if (n == 0) return;
    if (!forest.has_children(id)) continue;
    forest.split(id, now);
    --n;
  }
}

// The epoch ends of a run of `total` photons whose decisions split `per_epoch` nodes at each end.
std::vector<std::uint64_t> epoch_ends(std::uint64_t total, std::size_t per_epoch) {
  Forest forest = many_patches();
  std::vector<std::uint64_t> ends;
  for (std::uint64_t done = 0; done < total;) {
    done = epoch_end(done, total, 0, forest);
    ends.push_back(done);
    split_some(forest, per_epoch, done);
  }
  return ends;
}

TEST(Epochs, NodesStartedBeforeAPhotonIgnoreTheSplitsMadeAtIt) {
  Forest forest = many_patches();
  const std::size_t start = forest.size();
  EXPECT_EQ(nodes_started_before(forest, 0), 0u);  // nothing started before photon 0
  EXPECT_EQ(nodes_started_before(forest, 1), start);
  split_some(forest, 10, 50000);
  ASSERT_GT(forest.size(), start);
  // The same before and after the splits at 50000 (the look-ahead sizes the next epoch before the
  // decision arrives), and in a checkpoint written there.
  EXPECT_EQ(nodes_started_before(forest, 50000), start);
  EXPECT_EQ(nodes_started_before(forest, 50001), forest.size());
}

TEST(Epochs, ALargeForestGetsEpochsOfSeveralPhotonsPerNode) {
  const Forest forest = many_patches();  // 15000 nodes: more than 10^4 / kEpochPhotonsPerNode
  const std::uint64_t done = 20000;      // past the measure points' early cuts: 30000 is next
  const std::uint64_t end = epoch_end(done, 1000000000, 0, forest);
  EXPECT_EQ(end, 30000u);  // cut at the measure point
  const std::uint64_t after = epoch_end(100000, 1000000000, 0, forest);  // 200000 is the next cut
  EXPECT_EQ(after - 100000, kEpochPhotonsPerNode * forest.size());       // not 10^4, nor 100000 / 16
}

// Every run is, exactly, every shorter run of the measure-point budgets: its epochs end at each of
// them, and up to a budget its epochs are those of the run of that budget (with the same splits).
TEST(Epochs, EveryRunEndsAtEachMeasurePointAndStartsAsTheShorterRuns) {
  const std::vector<std::uint64_t> longer = epoch_ends(3000000, 40);
  for (std::uint64_t budget : {1000, 2000, 3000, 5000, 10000, 20000, 30000, 50000, 100000, 200000, 300000,
                               500000, 1000000, 2000000, 3000000}) {
    const std::vector<std::uint64_t> shorter = epoch_ends(budget, 40);
    ASSERT_LE(shorter.size(), longer.size());
    for (std::size_t k = 0; k < shorter.size(); ++k) ASSERT_EQ(shorter[k], longer[k]) << "budget " << budget;
    EXPECT_EQ(shorter.back(), budget);
  }
}

}  // namespace
}  // namespace hmcrad
