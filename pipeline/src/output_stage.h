// The run's output folder: staged in out_dir/.partial, written there file by file, and moved
// into place at the end (report.json last), so a folder never looks complete before it is.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "cloud_store.h"
#include "fusemap/backend/pose_graph.h"
#include "fusemap/core/se3.h"
#include "fusemap/core/types.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"

namespace fusemap::pipeline {

/// Writes `text` to `path`, creating its folder. Throws InputError when it cannot.
void WriteText(const std::filesystem::path& path, const std::string& text);

/// A fresh out_dir/.partial that takes every file until the run is complete (the clouds and the
/// report of an aborted run removed). Throws InputError when out_dir is not writable.
std::filesystem::path PrepareOutput(const std::string& out_dir);

/// Removes the files an earlier run left in out_dir (those its manifest.json lists; a folder of a
/// fusemap without manifests loses the folders this run writes again), then moves every entry of
/// the staging folder into place, report.json last, so that its presence means a complete run.
void Commit(const std::filesystem::path& partial, const std::filesystem::path& out_dir);

/// timing.csv: front-end and back-end seconds and the key frames so far, per scan.
std::string TimingCsv(const std::vector<double>& frontend_s, const std::vector<double>& backend_s,
                      const std::vector<int>& keyframes);

/// The trajectories, the map (tiles + overview or one map.pcd), the graph and timing.csv into
/// `partial`; the map's counts and its sharpness go to `result`.
void WriteRunFiles(const std::filesystem::path& partial, const PipelineConfig& config,
                   const std::vector<StampedPose>& kf_traj,
                   const std::vector<StampedPose>& odom_traj, const SE3& T_b_l,
                   SharedCloudStore& clouds, const PoseGraph& g2o, const std::string& timing_csv,
                   RunResult* result);

}  // namespace fusemap::pipeline
