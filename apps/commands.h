// The fusemap subcommands. main.cpp (the only file that includes CLI11) parses the options into
// these structs and calls the Run* functions; each returns the process exit code.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace fusemap::app {

struct DemoOptions {
  std::string out_dir = "fusemap_demo";
  bool json = false;
};
int RunDemo(const DemoOptions& options);

/// `fusemap posegraph`: optimizes a g2o pose graph (VERTEX_SE3:QUAT / EDGE_SE3:QUAT / FIX).
struct PoseGraphOptions {
  std::string input;
  std::string output;  ///< optimized graph, g2o format (none when empty)
  int max_iterations = 100;
  int threads = 2;
  bool json = false;
  bool strict = false;             ///< refuse information matrices that are not positive definite
  std::string start = "auto";      ///< auto, given or chordal (PoseGraphStart)
  std::string loop_loss = "none";  ///< none, cauchy (scale 1) or gnc, on loop edges
};
int RunPoseGraph(const PoseGraphOptions& options);

/// `fusemap imu-check`: pre-integration residuals and NEES between ground-truth states.
struct ImuCheckCommandOptions {
  std::string imu;  ///< EuRoC imu0/data.csv form
  std::string gt;   ///< EuRoC state_groundtruth_estimate0 form
  double window_s = 0.5;
  std::string noise_yaml;  ///< EuRoC sensor.yaml keys or fusemap's imu.noise keys
  /// Densities given on the command line (over the YAML's and the defaults).
  std::optional<double> acc_white, gyro_white, acc_bias_rw, gyro_bias_rw;
  double max_gap_s = 0.1;
  bool json = false;
};
int RunImuCheckCommand(const ImuCheckCommandOptions& options);

/// `fusemap sim`: simulates a drive and writes it in KITTI raw layout with ground truth.
struct SimOptions {
  std::string out_dir;
  std::string config;          ///< YAML over the defaults (empty: defaults)
  std::string trajectory;      ///< a pose file instead of the procedural city drive
  std::string format = "tum";  ///< kitti-poses | tum | oxts
  std::string times, calib;    ///< kitti-poses: times.txt and calib.txt (default: beside)
  long long seed = -1;         ///< >= 0: overrides the config's seed
  bool json = false;
};
int RunSim(const SimOptions& options);

/// `fusemap eval`: APE / RPE (evo's definitions) and KITTI's segment metric of EST against REF.
struct EvalCommandOptions {
  std::string ref;
  std::string est;
  std::string format = "auto";     ///< tum | kitti | auto (from the column count)
  std::string align = "se3";       ///< se3 | sim3 | origin | none
  std::string relation = "trans";  ///< trans | rot | full
  double rpe_delta = 1.0;
  std::string rpe_unit = "frames";  ///< frames | m
  bool rpe_pairs_from_ref = false;
  double t_max_diff = 0.01;  ///< association window [s]
  double t_offset = 0.0;     ///< added to the estimate's stamps [s]
  bool json = false;
  bool series = false;  ///< with --json: also the per-pose errors and the aligned positions
};
int RunEval(const EvalCommandOptions& options);

/// `fusemap kitti-info DRIVE`: counts, rates, path length and extrinsics of a KITTI raw drive.
struct KittiInfoOptions {
  std::string drive;
  bool load_scans = false;  ///< also load every scan and count its points
  bool json = false;
};
int RunKittiInfo(const KittiInfoOptions& options);

/// `fusemap bag-info FILE`: topics, types, counts and rates of a ROS1 bag or a ROS 2 bag folder.
struct BagInfoOptions {
  std::string file;
  bool json = false;
};
int RunBagInfo(const BagInfoOptions& options);

/// `fusemap run DATASET --out DIR [--config FILE]`: the mapping pipeline end to end.
struct RunOptions {
  std::string dataset;  ///< any form of RunInputForms()
  std::string out_dir;
  std::string config;     ///< YAML over the defaults (empty: defaults)
  bool quiet = false;     ///< no progress bar
  bool json = false;      ///< print the summary as JSON
  bool ablation = false;  ///< also the back end on each factor subset (report's ablation table)
  bool html = true;       ///< make report.html and plots/ (needs /usr/bin/python3 + matplotlib)
  std::string odometry;   ///< --odometry: another front end's lidar pose per scan
  std::string reference;  ///< --reference: poses to evaluate against (not ground truth)
};
int RunRun(const RunOptions& options);
/// The input forms `fusemap run` accepts, for its --help.
std::string RunInputForms();

/// `fusemap report DIR`: (re)makes DIR/report.html and DIR/plots/ from a finished run.
struct ReportOptions {
  std::string out_dir;
};
int RunReport(const ReportOptions& options);

}  // namespace fusemap::app
