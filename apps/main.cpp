// fusemap command-line entry point: parses options, dispatches to the subcommands, and turns
// fusemap's errors into one clear message and a non-zero exit code.
#include <CLI/CLI.hpp>
#include <exception>
#include <functional>
#include <iostream>
#include <string>

#include "commands.h"
#include "fusemap/core/error.h"

int main(int argc, char** argv) {
  using namespace fusemap::app;
  CLI::App app{"fusemap: factor-graph lidar / IMU / GNSS / wheel-encoder mapping"};
  app.require_subcommand(1);
  std::function<int()> action;

  DemoOptions demo;
  auto* demo_cmd = app.add_subcommand("demo", "Run the built-in demo (needs nothing downloaded)");
  demo_cmd->add_option("--out", demo.out_dir, "Output folder");
  demo_cmd->add_flag("--json", demo.json, "Print the figures as JSON");
  demo_cmd->callback([&] { action = [&] { return RunDemo(demo); }; });

  PoseGraphOptions posegraph;
  auto* pg_cmd =
      app.add_subcommand("posegraph", "Optimize a g2o pose graph and report chi2 before and after");
  pg_cmd->add_option("input", posegraph.input, "Input graph (.g2o)")->required();
  pg_cmd->add_option("--out", posegraph.output, "Write the optimized graph here (.g2o)");
  pg_cmd->add_option("--max-iterations", posegraph.max_iterations, "Iteration limit")
      ->capture_default_str();
  pg_cmd->add_option("--threads", posegraph.threads, "Solver threads")->capture_default_str();
  pg_cmd->add_flag("--json", posegraph.json, "Print the figures as JSON");
  pg_cmd
      ->add_option("--start", posegraph.start,
                   "Start: given poses, chordal initialization, or auto (the lower chi2)")
      ->check(CLI::IsMember({"auto", "given", "chordal"}))
      ->capture_default_str();
  pg_cmd
      ->add_option("--loop-loss", posegraph.loop_loss,
                   "On loop edges (ids not consecutive): none, cauchy (scale 1) or gnc "
                   "(graduated non-convexity, truncated least squares gated at chi2_6(0.99))")
      ->check(CLI::IsMember({"none", "cauchy", "gnc"}))
      ->capture_default_str();
  pg_cmd->add_flag("--strict", posegraph.strict,
                   "Refuse information matrices that are not positive definite (default: project "
                   "them, clamping eigenvalues at 1e-6 of the largest, and count them)");
  pg_cmd->callback([&] { action = [&] { return RunPoseGraph(posegraph); }; });

  ImuCheckCommandOptions imu_check;
  auto* imu_cmd = app.add_subcommand(
      "imu-check", "Pre-integrate the IMU between ground-truth states: residuals and NEES");
  imu_cmd->add_option("--imu", imu_check.imu, "IMU CSV (EuRoC imu0/data.csv form)")->required();
  imu_cmd
      ->add_option("--gt", imu_check.gt,
                   "Ground truth CSV (EuRoC state_groundtruth_estimate0 form)")
      ->required();
  imu_cmd->add_option("--window", imu_check.window_s, "Window length [s]")->capture_default_str();
  imu_cmd->add_option("--noise", imu_check.noise_yaml,
                      "YAML with the noise densities (EuRoC sensor.yaml keys or imu.noise.*)");
  const auto density = [&](const char* name, std::optional<double>& value, const char* help) {
    imu_cmd->add_option_function<double>(
        name, [&value](const double& v) { value = v; }, help);
  };
  density("--acc-noise", imu_check.acc_white, "Accelerometer white noise [m/s^2/sqrt(Hz)]");
  density("--gyro-noise", imu_check.gyro_white, "Gyro white noise [rad/s/sqrt(Hz)]");
  density("--acc-random-walk", imu_check.acc_bias_rw,
          "Accelerometer bias random walk [m/s^3/sqrt(Hz)]");
  density("--gyro-random-walk", imu_check.gyro_bias_rw, "Gyro bias random walk [rad/s^2/sqrt(Hz)]");
  imu_cmd
      ->add_option("--max-gap", imu_check.max_gap_s, "Largest accepted gap between IMU samples [s]")
      ->capture_default_str();
  imu_cmd->add_flag("--json", imu_check.json, "Print the figures as JSON");
  imu_cmd->callback([&] { action = [&] { return RunImuCheckCommand(imu_check); }; });

  SimOptions sim;
  auto* sim_cmd =
      app.add_subcommand("sim", "Simulate a drive, written in KITTI raw layout with ground truth");
  sim_cmd->add_option("--out", sim.out_dir, "Output folder")->required();
  sim_cmd->add_option("--config", sim.config, "Simulator YAML (defaults for every missing key)");
  sim_cmd->add_option("--trajectory", sim.trajectory,
                      "Pose file to follow instead of the city drive");
  sim_cmd->add_option("--format", sim.format, "kitti-poses | tum | oxts")->capture_default_str();
  sim_cmd->add_option("--times", sim.times, "kitti-poses: times.txt (default ../sequences/NN/)");
  sim_cmd->add_option("--calib", sim.calib,
                      "kitti-poses: calib.txt with Tr (default ../sequences/NN/)");
  sim_cmd->add_option("--seed", sim.seed, "Random seed (overrides the config)");
  sim_cmd->add_flag("--json", sim.json, "Print the summary as JSON");
  sim_cmd->callback([&] { action = [&] { return RunSim(sim); }; });

  EvalCommandOptions ev;
  auto* eval_cmd =
      app.add_subcommand("eval", "APE / RPE (as evo computes them) and KITTI's segment metric");
  eval_cmd->add_option("--ref", ev.ref, "Reference (ground-truth) trajectory file")->required();
  eval_cmd->add_option("--est", ev.est, "Estimated trajectory file")->required();
  eval_cmd->add_option("--format", ev.format, "tum | kitti | auto")->capture_default_str();
  eval_cmd->add_option("--align", ev.align, "se3 | sim3 | origin | none")->capture_default_str();
  eval_cmd->add_option("--relation", ev.relation, "trans | rot | full")->capture_default_str();
  eval_cmd->add_option("--rpe-delta", ev.rpe_delta, "RPE pair distance")->capture_default_str();
  eval_cmd->add_option("--rpe-unit", ev.rpe_unit, "frames | m")->capture_default_str();
  eval_cmd->add_flag("--rpe-pairs-from-ref", ev.rpe_pairs_from_ref,
                     "RPE metre pairs from the reference path");
  eval_cmd->add_option("--t-max-diff", ev.t_max_diff, "Association window [s]")
      ->capture_default_str();
  eval_cmd->add_option("--t-offset", ev.t_offset, "Offset added to the estimate's stamps [s]")
      ->capture_default_str();
  eval_cmd->add_flag("--json", ev.json, "Print the result as JSON");
  eval_cmd->add_flag("--series", ev.series,
                     "With --json: per-pose errors and aligned positions too");
  eval_cmd->callback([&] { action = [&] { return RunEval(ev); }; });

  KittiInfoOptions kinfo;
  auto* kinfo_cmd =
      app.add_subcommand("kitti-info", "Summarize a KITTI raw drive folder as fusemap reads it");
  kinfo_cmd->add_option("drive", kinfo.drive, "Drive folder <date>/<date>_drive_<n>_sync")
      ->required();
  kinfo_cmd->add_flag("--load-scans", kinfo.load_scans, "Load every scan and count its points");
  kinfo_cmd->add_flag("--json", kinfo.json, "Print the summary as JSON");
  kinfo_cmd->callback([&] { action = [&] { return RunKittiInfo(kinfo); }; });

  BagInfoOptions bag_info;
  auto* bag_cmd = app.add_subcommand(
      "bag-info", "List the topics, types, counts and rates of a ROS 1 or ROS 2 bag");
  bag_cmd->add_option("file", bag_info.file, "The .bag file, or a ROS 2 bag folder")->required();
  bag_cmd->add_flag("--json", bag_info.json, "Print the summary as JSON");
  bag_cmd->callback([&] { action = [&] { return RunBagInfo(bag_info); }; });

  RunOptions run;
  auto* run_cmd =
      app.add_subcommand("run", "Map a drive or a folder of scans: trajectory, map, graph, report");
  run_cmd->footer("The dataset is " + RunInputForms() + ".");
  run_cmd->add_option("dataset", run.dataset, "The input (its forms below)")->required();
  run_cmd->add_option("--out", run.out_dir, "Output folder")->required();
  run_cmd->add_option("--config", run.config,
                      "Pipeline YAML (defaults for every missing key; docs/config.md)");
  run_cmd->add_flag("--quiet", run.quiet, "No progress bar");
  run_cmd->add_flag("--json", run.json, "Print the summary as JSON");
  run_cmd->add_flag("--ablation", run.ablation,
                    "Also run the back end on each factor subset: lidar odometry, + loops, + IMU, "
                    "+ IMU + encoder, + GNSS, all");
  run_cmd->add_flag("!--no-html", run.html, "Do not make report.html and plots/");
  run_cmd->add_option("--odometry", run.odometry,
                      "Another front end's lidar pose per scan (KITTI 3x4 or TUM lines): each "
                      "scan's prediction and an odometry factor between key frames");
  run_cmd->add_option("--reference", run.reference,
                      "Poses to evaluate against instead of ground truth (KITTI 3x4, one per scan, "
                      "or TUM); reported as a reference, not ground truth");
  run_cmd->callback([&] { action = [&] { return RunRun(run); }; });

  ReportOptions report;
  auto* report_cmd =
      app.add_subcommand("report", "Make report.html and plots/ from the outputs of fusemap run");
  report_cmd->add_option("dir", report.out_dir, "Output folder of a finished run")->required();
  report_cmd->callback([&] { action = [&] { return RunReport(report); }; });

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // A bad command line is bad input like any other: one line and exit code 2.
    std::string message = e.what();
    for (char& c : message) {
      if (c == '\n') c = ' ';
    }
    std::cerr << "fusemap: error: " << message << " (fusemap --help lists the options)\n";
    return 2;
  }
  try {
    return action();
  } catch (const fusemap::Error& e) {
    std::cerr << "fusemap: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "fusemap: internal error: " << e.what() << "\n";
    return 3;
  }
}
