// The voxel maps' storage: the growable key index against std::unordered_map through a long
// seeded run of inserts and erases, and a plane map whose key frames come and go against one
// built afresh from the key frames it still holds; the nearest plane within a gate against a
// search over every plane, and the k nearest against a sorted list of all; moments summed from
// fine voxels into coarse ones against the coarse voxels accumulated directly.
#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <limits>
#include <random>
#include <tuple>
#include <unordered_map>

#include "fusemap/core/error.h"
#include "fusemap/frontend/voxel.h"
#include "fusemap/frontend/voxel_plane_map.h"

namespace fusemap::frontend {
namespace {

TEST(KeyIndex, AgreesWithAHashMapThroughInsertsAndErases) {
  std::mt19937_64 rng(7);
  // Keys from a small range, so that inserts, overwrites and erases of present and absent keys
  // all happen often, and probe runs wrap around the table's end.
  std::uniform_int_distribution<uint64_t> key(0, 3000);
  std::uniform_int_distribution<int> op(0, 2);
  KeyIndex index;
  std::unordered_map<uint64_t, uint32_t> reference;
  for (uint32_t step = 0; step < 200000; ++step) {
    const uint64_t k = PackVoxel(static_cast<int64_t>(key(rng)) - 1500, 3, -2);
    if (op(rng) == 0) {
      index.Erase(k);
      reference.erase(k);
    } else {
      index.Set(k, step);
      reference[k] = step;
    }
    if (step % 997 == 0) {
      ASSERT_EQ(index.size(), reference.size()) << "step " << step;
      for (int64_t x = -1500; x <= 1500; ++x) {
        const uint64_t q = PackVoxel(x, 3, -2);
        const auto it = reference.find(q);
        ASSERT_EQ(index.Find(q), it == reference.end() ? KeyIndex::kNone : it->second)
            << "key " << x << " at step " << step;
      }
    }
  }
}

TEST(KeyIndex, EmptiesAndRefills) {
  KeyIndex index;
  for (uint32_t i = 0; i < 10000; ++i) index.Set(PackVoxel(i, -static_cast<int64_t>(i), 0), i);
  EXPECT_EQ(index.size(), 10000u);
  for (uint32_t i = 0; i < 10000; ++i) index.Erase(PackVoxel(i, -static_cast<int64_t>(i), 0));
  EXPECT_EQ(index.size(), 0u);
  EXPECT_EQ(index.Find(PackVoxel(5, -5, 0)), KeyIndex::kNone);
  index.Set(PackVoxel(5, -5, 0), 42);
  EXPECT_EQ(index.Find(PackVoxel(5, -5, 0)), 42u);
}

// Points on a few walls and the ground around `centre`, with noise.
std::vector<Eigen::Vector3d> Scene(const Eigen::Vector3d& centre, std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(-10.0, 10.0), noise(-0.01, 0.01);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 4000; ++i) {
    const double a = u(*rng), b = u(*rng);
    switch (i % 3) {
      case 0:
        pts.emplace_back(a, b, noise(*rng));
        break;
      case 1:
        pts.emplace_back(a, 8.0 + noise(*rng), 0.2 * (b + 10.0));
        break;
      default:
        pts.emplace_back(-8.0 + noise(*rng), a, 0.2 * (b + 10.0));
        break;
    }
    pts.back() += centre;
  }
  return pts;
}

std::vector<std::tuple<double, double, double, int>> SortedTargets(const VoxelPlaneMap& map) {
  std::vector<std::tuple<double, double, double, int>> out;
  for (const PlaneTarget& t : map.targets()) {
    out.emplace_back(t.mean.x(), t.mean.y(), t.mean.z(), t.n);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(VoxelPlaneMap, SlidingKeyFramesMatchAFreshMap) {
  std::mt19937_64 rng(3);
  VoxelPlaneMapOptions mo;
  mo.voxel_size = 1.0;
  VoxelPlaneMap sliding(mo);
  std::deque<std::vector<Eigen::Vector3d>> held;
  std::deque<VoxelContribution> added;
  for (int k = 0; k < 60; ++k) {
    held.push_back(Scene(Eigen::Vector3d(1.3 * k, 0.4 * k, 0.0), &rng));
    added.push_back(sliding.Accumulate(held.back()));
    sliding.Add(added.back());
    while (held.size() > 8) {
      sliding.Remove(added.front());
      added.pop_front();
      held.pop_front();
    }
    sliding.Update();
  }
  VoxelPlaneMap fresh(mo);
  for (const auto& pts : held) fresh.Add(fresh.Accumulate(pts));
  fresh.Update();
  ASSERT_EQ(sliding.NumVoxels(), fresh.NumVoxels());
  ASSERT_GT(fresh.NumPlanes(), 100u);
  const auto a = SortedTargets(sliding), b = SortedTargets(fresh);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    // Moments added and taken away again leave rounding in the sums, nothing more.
    EXPECT_NEAR(std::get<0>(a[i]), std::get<0>(b[i]), 1e-9);
    EXPECT_NEAR(std::get<1>(a[i]), std::get<1>(b[i]), 1e-9);
    EXPECT_NEAR(std::get<2>(a[i]), std::get<2>(b[i]), 1e-9);
    EXPECT_EQ(std::get<3>(a[i]), std::get<3>(b[i]));
  }
  // Nearest-target queries agree as well.
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d q(70.0 + 0.05 * i, 20.0 + 0.03 * i, 0.5);
    double d_s = 0.0, d_f = 0.0;
    const int s = sliding.Nearest(q, 4.0, &d_s), f = fresh.Nearest(q, 4.0, &d_f);
    ASSERT_EQ(s < 0, f < 0);
    if (s >= 0) {
      EXPECT_NEAR(d_s, d_f, 1e-9);
    }
  }
}

TEST(VoxelPlaneMap, CoarsenedMomentsAreTheCoarseVoxelsOwn) {
  std::mt19937_64 rng(5);
  // Around the origin, so that negative voxel coordinates are summed into their parents too.
  const std::vector<Eigen::Vector3d> pts = Scene(Eigen::Vector3d(-3.7, 2.2, -0.4), &rng);
  VoxelPlaneMapOptions fine_options, coarse_options;
  fine_options.voxel_size = 0.5;
  coarse_options.voxel_size = 1.0;
  const VoxelContribution fine = VoxelPlaneMap(fine_options).Accumulate(pts);
  const VoxelContribution direct = VoxelPlaneMap(coarse_options).Accumulate(pts);
  const VoxelContribution coarsened = VoxelPlaneMap::Coarsen(fine, 0.5, 2);
  ASSERT_EQ(coarsened.cells.size(), direct.cells.size());
  ASSERT_GT(direct.cells.size(), 300u);
  std::unordered_map<uint64_t, VoxelMoments> by_key;
  for (const auto& [key, m] : direct.cells) by_key[key] = m;
  for (const auto& [key, m] : coarsened.cells) {
    const auto it = by_key.find(key);
    ASSERT_NE(it, by_key.end()) << "voxel " << UnpackVoxel(key).transpose();
    EXPECT_EQ(m.n, it->second.n);
    // The same sums in another order, moved by exact multiples of the fine size: rounding only.
    EXPECT_LT((m.sum - it->second.sum).norm(), 1e-10 * m.n);
    EXPECT_LT((m.sum_sq - it->second.sum_sq).norm(), 1e-10 * m.n);
  }
  // So the two maps fit the same planes.
  VoxelPlaneMap a(coarse_options), b(coarse_options);
  a.Add(coarsened);
  a.Update();
  b.Add(direct);
  b.Update();
  const auto ta = SortedTargets(a), tb = SortedTargets(b);
  ASSERT_EQ(ta.size(), tb.size());
  for (size_t i = 0; i < ta.size(); ++i) {
    EXPECT_NEAR(std::get<0>(ta[i]), std::get<0>(tb[i]), 1e-9);
    EXPECT_EQ(std::get<3>(ta[i]), std::get<3>(tb[i]));
  }
  // A factor of one is the contribution itself; bad arguments are refused.
  const VoxelContribution same = VoxelPlaneMap::Coarsen(fine, 0.5, 1);
  ASSERT_EQ(same.cells.size(), fine.cells.size());
  EXPECT_EQ(same.cells[7].second.n, fine.cells[7].second.n);
  EXPECT_THROW(VoxelPlaneMap::Coarsen(fine, 0.5, 0), ConfigError);
  EXPECT_THROW(VoxelPlaneMap::Coarsen(fine, 0.0, 2), ConfigError);
}

TEST(VoxelPlaneMap, NearestWithinTheGateIsTheClosestMeanOfAll) {
  std::mt19937_64 rng(5);
  VoxelPlaneMap map;
  map.Insert(Scene(Eigen::Vector3d::Zero(), &rng));
  ASSERT_GT(map.NumPlanes(), 50u);
  std::uniform_real_distribution<double> u(-14.0, 14.0);
  int found = 0, none = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), 0.3 * u(rng));
    const double gate_sq = (i % 2 == 0) ? 1.0 : 9.0;  // 1 m and 3 m
    double best = std::numeric_limits<double>::infinity();
    int expected = -1;
    for (size_t k = 0; k < map.targets().size(); ++k) {
      const double d2 = (map.targets()[k].mean - q).squaredNorm();
      if (d2 <= gate_sq && d2 < best) {
        best = d2;
        expected = static_cast<int>(k);
      }
    }
    double d2 = -1.0;
    const int got = map.Nearest(q, gate_sq, &d2);
    ASSERT_EQ(got, expected) << "query " << i;
    if (got >= 0) {
      EXPECT_EQ(d2, best);
      ++found;
    } else {
      ++none;
    }
  }
  // Both outcomes are exercised.
  EXPECT_GT(found, 200);
  EXPECT_GT(none, 200);
}

TEST(VoxelPlaneMap, NearestKAreTheClosestMeansInOrderAndStartWithNearest) {
  std::mt19937_64 rng(6);
  VoxelPlaneMap map;
  map.Insert(Scene(Eigen::Vector3d::Zero(), &rng));
  ASSERT_GT(map.NumPlanes(), 50u);
  std::uniform_real_distribution<double> u(-14.0, 14.0);
  int short_lists = 0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), 0.3 * u(rng));
    const double gate_sq = (i % 2 == 0) ? 1.0 : 9.0;
    std::vector<double> all;
    for (const PlaneTarget& t : map.targets()) {
      const double d2 = (t.mean - q).squaredNorm();
      if (d2 <= gate_sq) all.push_back(d2);
    }
    std::sort(all.begin(), all.end());
    const int k = 4;
    int idx[k];
    double d2[k];
    const int n = map.NearestK(q, gate_sq, k, idx, d2);
    ASSERT_EQ(n, std::min<int>(k, static_cast<int>(all.size()))) << "query " << i;
    if (n < k) ++short_lists;
    for (int j = 0; j < n; ++j) {
      EXPECT_EQ(d2[j], all[static_cast<size_t>(j)]);
      EXPECT_EQ((map.targets()[static_cast<size_t>(idx[j])].mean - q).squaredNorm(), d2[j]);
    }
    double d_one = -1.0;
    ASSERT_EQ(map.Nearest(q, gate_sq, &d_one), n > 0 ? idx[0] : -1);
  }
  EXPECT_GT(short_lists, 100);  // fewer than k within the gate is exercised too
}

}  // namespace
}  // namespace fusemap::frontend
