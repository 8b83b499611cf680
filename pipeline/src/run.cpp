#include "fusemap/pipeline/run.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tbb/task_arena.h>
#include <thread>

#include "fusemap/core/conventions.h"
#include "fusemap/core/error.h"
#include "fusemap/eval/evaluate.h"
#include "fusemap/eval/map_sharpness.h"
#include "fusemap/frontend/keyframe_store.h"
#include "fusemap/frontend/map_builder.h"
#include "fusemap/frontend/odometry.h"
#include "fusemap/io/geodetic.h"
#include "fusemap/io/pcd.h"
#include "fusemap/io/tiled_map.h"
#include "fusemap/io/trajectory_io.h"
#include "fusemap/pipeline/run_files.h"
#include "bounded_queue.h"
#include "ablation_stage.h"
#include "cloud_store.h"
#include "evaluation_stage.h"
#include "output_stage.h"
#include "dataset.h"
#include "reference_eval.h"
#include "report_json.h"
#include "run_setup.h"
#include "motion_stage.h"
#include "graph_session.h"
#include "odometry_prior.h"
#include "motion_run.h"
#include "fusemap/pipeline/scan_check.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;
constexpr double kDegToRad = M_PI / 180.0;

// The front end's reasons for skipping a scan, as report.json names them.
const char* WarningName(frontend::ScanWarning w) {
  switch (w) {
    case frontend::ScanWarning::kNone: return "skipped";
    case frontend::ScanWarning::kNoFinitePoints: return "no_finite_points";
    case frontend::ScanWarning::kTooFewPoints: return "too_few_points";
    case frontend::ScanWarning::kStampNotIncreasing: return "stamp_not_increasing";
    case frontend::ScanWarning::kRegistrationFailed: return "registration_failed";
    case frontend::ScanWarning::kImplausibleJump: return "implausible_jump";
    case frontend::ScanWarning::kNewSegment: return "new_segment";
  }
  return "skipped";
}

// Whether a skip reason is the run's own scan check (scan_check.h) rather than the front end's.
bool ScanFaultReason(const std::string& reason) {
  for (const auto& [name, count] : frontend::OdometryWarnings().ByReason()) {
    if (name == reason) return false;
  }
  return true;
}

// Skipped scans by reason: how many, and the first of each (for the note naming its file).
struct SkippedScans {
  std::map<std::string, int> count;
  std::map<std::string, size_t> first_scan;
  void Add(const std::string& reason, size_t scan) {
    if (count[reason]++ == 0) first_scan[reason] = scan;
  }
  std::string Note(const std::string& reason, const std::string& first_file) const {
    return std::to_string(count.at(reason)) + " scan(s) skipped: " + reason + " (first: scan " +
           std::to_string(first_scan.at(reason)) + ", " + first_file + ")";
  }
};

// Reads the scans ahead of the front end on a thread of its own, at most `depth` of them waiting,
// so that reading a drive from disk overlaps registering the scans before. A scan that cannot be
// read is reported, with the reader's own error, when the front end asks for it.
class ScanReader {
 public:
  ScanReader(const SensorLog& log, size_t count, size_t depth)
      : log_(log), count_(count), queue_(depth), thread_([this] { Loop(); }) {}
  ~ScanReader() {
    queue_.Close(/*discard=*/true);
    thread_.join();
  }
  ScanReader(const ScanReader&) = delete;
  ScanReader& operator=(const ScanReader&) = delete;

  /// The next scan, in order, and what CheckScan found wrong with it.
  LidarScan Next(ScanFault* fault) {
    Item item;
    if (!queue_.Pop(&item)) throw Error("scan reader: asked past the last scan");
    if (item.error) std::rethrow_exception(item.error);
    *fault = item.fault;
    return std::move(item.scan);
  }

 private:
  struct Item {
    LidarScan scan;
    ScanFault fault = ScanFault::kNone;
    std::exception_ptr error;
  };
  void Loop() {
    for (size_t i = 0; i < count_; ++i) {
      Item item;
      try {
        item.scan = log_.LoadScan(i);
        item.fault = CheckScan(item.scan);
      } catch (...) {
        item.error = std::current_exception();
      }
      const bool failed = item.error != nullptr;
      if (!queue_.Push(std::move(item)) || failed) return;
    }
  }

  const SensorLog& log_;
  const size_t count_;
  BoundedQueue<Item> queue_;
  std::thread thread_;  // last: starts once the members above exist
};

// The main back end on a thread of its own, fed the key frames in order through a bounded queue:
// on two cores its graph work overlaps the front end's next scans. The session sees the same
// inputs in the same order as direct calls would give it, so the results are the same; with
// `threaded` false it is called in line (backend.threaded: false).
class BackendThread {
 public:
  BackendThread(GraphSession& session, size_t capacity, bool threaded,
                std::function<void(int)> before_keyframe)
      : session_(session),
        threaded_(threaded),
        before_keyframe_(std::move(before_keyframe)),
        queue_(capacity) {
    if (threaded_) thread_ = std::thread([this] { Loop(); });
  }
  ~BackendThread() {
    queue_.Close(/*discard=*/true);
    if (thread_.joinable()) thread_.join();
  }
  BackendThread(const BackendThread&) = delete;
  BackendThread& operator=(const BackendThread&) = delete;

  /// Queues a key frame, waiting while the queue is full; rethrows what the back end threw.
  void Push(KeyFrameInput in) {
    if (!threaded_) {
      Run(in);
      return;
    }
    // Only a failed back end closes the queue while the front end still pushes; it records its
    // error before closing, and the queue's lock orders the two.
    if (!queue_.Push(std::move(in))) {
      if (error_) std::rethrow_exception(error_);
      throw Error("back end: key frame pushed after the queue was closed");
    }
  }
  /// Waits until every queued key frame is in the graph; rethrows what the back end threw.
  void Drain() {
    if (!threaded_) return;
    queue_.Close(/*discard=*/false);
    thread_.join();
    if (error_) std::rethrow_exception(error_);
  }
  int loops() const { return loops_.load(); }
  /// True while the back-end thread is adding a key frame (never in line).
  bool busy() const { return busy_.load(std::memory_order_relaxed); }
  /// Back-end time of each key frame (complete after Drain()).
  const std::vector<double>& seconds() const { return seconds_; }

 private:
  void Loop() {
    // Below the front end in the scheduler (nice +10, which the solver's own threads inherit):
    // the back end takes the cycles the front end leaves and catches up through the queue.
    // Raising one's own nice value cannot fail for lack of privilege; were it refused, only the
    // sharing of the cores would differ, never a result.
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
    // The back end's parallel loops (loop-closure submaps and registration) in an arena of its
    // own with one slot: they run on this thread at its priority, not on the process's shared
    // worker threads, where they would sit between the front end's chunks at the front end's
    // priority. Their reductions are deterministic, so the results do not change.
    tbb::task_arena arena(1);
    KeyFrameInput in;
    while (queue_.Pop(&in)) {
      try {
        busy_.store(true, std::memory_order_relaxed);
        arena.execute([&] { Run(in); });
        busy_.store(false, std::memory_order_relaxed);
      } catch (...) {
        error_ = std::current_exception();
        queue_.Close(/*discard=*/true);
        return;
      }
    }
  }
  void Run(const KeyFrameInput& in) {
    if (before_keyframe_) before_keyframe_(static_cast<int>(seconds_.size()));
    const auto t0 = Clock::now();
    session_.AddKeyFrame(in);
    seconds_.push_back(Seconds(t0));
    loops_.store(session_.loops());
  }

  GraphSession& session_;
  const bool threaded_;
  const std::function<void(int)> before_keyframe_;
  BoundedQueue<KeyFrameInput> queue_;
  std::exception_ptr error_;  // written by the back end before it closes the queue
  std::atomic<int> loops_{0};
  std::atomic<bool> busy_{false};
  std::vector<double> seconds_;
  std::thread thread_;  // started in the constructor body, once the members above exist
};

}  // namespace

RunResult RunPipeline(const PipelineConfig& config_in, const std::string& dataset_path,
                      const std::string& out_dir, const ProgressCallback& progress,
                      const RunOptions& options) {
  config_in.Validate();
  const auto t_start = Clock::now();
  RunResult result;
  result.run_id = NewRunId();
  result.dataset = dataset_path;
  result.out_dir = out_dir;
  const DatasetKind kind = DetectDatasetKind(dataset_path);
  result.dataset_kind = DatasetKindName(kind);
  SensorLog log = ReadDataset(config_in, dataset_path, kind);
  result.read_time_s = Seconds(t_start);
  result.notes = log.notes;
  PipelineConfig effective = config_in;
  ApplyStatedNoise(log, &effective, &result.notes);
  const PipelineConfig& config = effective;
  if (config.extrinsics.override_T_b_l && log.extrinsics.has_T_b_l) {
    result.notes.push_back("extrinsics.override_T_b_l: the configured T_b_l replaces the log's");
  }
  if (log.scans.empty()) {
    const bool bag = kind == DatasetKind::kRosbag1 || kind == DatasetKind::kRosbag2;
    return RunWithoutLidar(config, bag, std::move(log), std::move(result), out_dir, options,
                           t_start);
  }

  SE3 T_b_l = log.extrinsics.T_b_l;
  if (config.extrinsics.override_T_b_l) {
    const Eigen::Vector3d r = config.extrinsics.rpy_b_l_deg * kDegToRad;
    const Eigen::Quaterniond q = Eigen::AngleAxisd(r.z(), Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(r.y(), Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(r.x(), Eigen::Vector3d::UnitX());
    T_b_l = SE3(q, config.extrinsics.t_b_l);
  }
  const SE3 T_l_b = T_b_l.Inverse();
  // --odometry and --reference (odometry_prior.h), read before any output exists.
  std::optional<ExternalPoses> prior;
  if (!options.odometry_path.empty()) prior = ReadOdometryPrior(options.odometry_path, log);
  std::vector<StampedPose> reference;
  std::string reference_format;
  if (!options.reference_path.empty()) {
    reference = ReadReferencePoses(options.reference_path, log, T_b_l, &reference_format);
    result.reference_path = options.reference_path;
  }
  const std::vector<StampedPose>& truth = reference.empty() ? log.ground_truth : reference;
  result.evaluated_against = !reference.empty()        ? "reference, not ground truth"
                             : !log.ground_truth.empty() ? "ground truth"
                                                         : "none";
  const fs::path partial = PrepareOutput(out_dir);
  WriteText(partial / "config.yaml", PipelineConfigToYaml(config));
  std::vector<StampedPose> odom_traj;

  SessionContext ctx;
  ctx.config = &config;
  ctx.log = &log;
  ctx.T_b_l = T_b_l;
  ctx.has_gt = !log.ground_truth.empty();
  ctx.has_imu = log.imu.size() >= 2;
  ctx.has_wheel = log.wheel.size() >= 2;
  ctx.has_odometry_prior = prior.has_value();
  AddInputNotes(config, kind, prior ? &*prior : nullptr, options.reference_path, reference_format,
                !log.ground_truth.empty(), &result.notes);
  SetUpGnss(config, log, &ctx, &result.notes);
  result.gnss_source = ctx.gnss_source == GnssSource::kLog     ? "log"
                       : ctx.gnss_source == GnssSource::kTruth ? "truth"
                                                               : "none";
  const FactorSwitches requested = config.factors;
  if (config.factors.imu && !ctx.has_imu)
    result.notes.push_back("imu factors off: the log has no IMU samples");
  if (config.factors.wheel && !ctx.Available(requested).wheel) {
    result.notes.push_back("wheel factors off: the log has no wheel speeds or no gyro");
  }

  const size_t n_scans =
      config.input.max_scans > 0
          ? std::min(log.scans.size(), static_cast<size_t>(config.input.max_scans))
          : log.scans.size();
  SE3 T_w_b0;
  if (ctx.has_gt && PoseAt(log.ground_truth, log.scans.front().t_ns, &T_w_b0)) {
    result.notes.push_back("start pose from the ground truth at the first scan");
  } else if (prior) {
    T_w_b0 = prior->T_w_l.front() * T_l_b;
    result.notes.push_back("start pose from the --odometry file's first pose (its world frame)");
  } else {
    T_w_b0 = ctx.has_imu ? LevelledStart(log.imu) : SE3();
    result.notes.push_back(ctx.has_imu ? "start pose levelled from the accelerometer (no ground "
                                         "truth at the first scan)"
                                       : "start pose: the first scan's frame (no ground truth, "
                                         "no IMU)");
  }

  frontend::OdometryOptions oo;
  // A scan folder's scans are taken as already motion-compensated (key-frame exports).
  oo.deskew = config.odometry.deskew && kind != DatasetKind::kScanFolder;
  oo.min_range = config.odometry.min_range_m;
  oo.max_range = config.odometry.max_range_m;
  oo.map_voxel = config.odometry.map_voxel_m;
  oo.source_voxel = config.odometry.source_voxel_m;
  oo.keyframe_voxel = config.odometry.keyframe_voxel_m;
  oo.keyframe_distance = config.odometry.keyframe_distance_m;
  oo.keyframe_angle_deg = config.odometry.keyframe_angle_deg;
  oo.local_map_keyframes = config.odometry.local_map_keyframes;
  oo.max_jump_translation = config.odometry.max_jump_translation_m;
  oo.max_jump_rotation_deg = config.odometry.max_jump_rotation_deg;
  oo.min_points = config.odometry.min_points;
  oo.initial_threshold = config.odometry.initial_threshold_m;
  oo.min_threshold = config.odometry.min_threshold_m;
  oo.adapt_to_scan = config.odometry.adapt_to_scan;
  oo.retry = config.odometry.retry;
  oo.max_failures_before_reset = config.odometry.max_failures_before_reset;
  oo.use_imu = config.odometry.use_imu_rotation && ctx.has_imu;
  oo.T_b_l = T_b_l;
  oo.keep_keyframe_points = false;  // the store below holds them, within its memory budget
  frontend::LidarOdometry odometry(oo, T_w_b0 * T_b_l);
  frontend::KeyFrameStoreOptions so;
  so.memory_budget_bytes = static_cast<size_t>(config.map.cloud_memory_mib * 1024.0 * 1024.0);
  so.scratch_dir = (fs::path(out_dir) / ".clouds").string();
  SharedCloudStore store(so);
  ctx.cloud_xyz = [&store](int k) { return store.GetXyz(k); };
  GraphSession main(ctx, requested);

  // The front end, feeding the main back end (on its own thread) key frame by key frame.
  std::vector<KeyFrameInput> kf_inputs;
  std::vector<double> scan_frontend_s;
  std::vector<int> scan_keyframes;
  std::vector<size_t> keyframe_scan;  // the scan that made each key frame
  size_t odometry_from = 0;           // first odometry pose of the next key frame's slice
  BackendThread backend(main, 64, config.backend.threaded, options.before_backend_keyframe);
  ScanReader reader(log, n_scans, 8);
  // While the back end is busy on its thread, the front end keeps to one core (its parallel
  // loops in a one-slot arena); otherwise it has every core. Nice values do not shield a parallel
  // loop: each waits for a worker that has to win a core back from the busy back end
  // (frontend_bench beside a busy loop at nice +10: 14.8 ms a scan instead of 8.0-8.8 ms), so on
  // the 36 km simulated drive the front end's time per scan followed the back end's load (+18 to
  // +27 % from the first to the last tenth). Always one core cost dense scans 40 % (KITTI 00
  // route). The loops' results do not depend on the arena, so neither does the run.
  tbb::task_arena one_core(1);
  SkippedScans skipped;
  int64_t prev_scan_ns = log.scans.front().t_ns;
  for (size_t i = 0; i < n_scans; ++i) {
    const auto t_scan = Clock::now();
    ScanFault fault = ScanFault::kNone;
    const LidarScan scan = reader.Next(&fault);
    frontend::OdometryStep step;  // skipped unless the front end takes the scan
    if (fault == ScanFault::kNone) {
      std::vector<ImuSample> imu;
      if (oo.use_imu) {
        const int64_t a = prev_scan_ns - SecToNs(0.02),
                      b = std::max(scan.t_end_ns, scan.t_ns) + SecToNs(0.02);
        auto it = std::lower_bound(log.imu.begin(), log.imu.end(), a,
                                   [](const ImuSample& s, int64_t t) { return s.t_ns < t; });
        for (; it != log.imu.end() && it->t_ns <= b; ++it) imu.push_back(*it);
      }
      prev_scan_ns = scan.t_ns;
      const SE3* T_prior_l = prior ? &prior->T_w_l[i] : nullptr;
      if (backend.busy()) {
        one_core.execute([&] { step = odometry.Process(scan, imu, T_prior_l); });
      } else {
        step = odometry.Process(scan, imu, T_prior_l);
      }
    } else {
      skipped.Add(ScanFaultName(fault), i);
    }
    if (step.status == frontend::ScanStatus::kSkipped) {
      ++result.skipped_scans;
      if (fault == ScanFault::kNone) skipped.Add(WarningName(step.warning), i);
    }
    // A scan that starts a new segment is skipped (placed at the prediction) but is the new
    // local map's first key frame: its pose belongs to the odometry.
    if (step.status != frontend::ScanStatus::kSkipped || step.keyframe) {
      const SE3 T = step.T_w_l * T_l_b;
      odom_traj.push_back({step.t_ns, T.q, T.p});
    }
    scan_frontend_s.push_back(Seconds(t_scan));
    if (step.keyframe) {
      const frontend::KeyFrame& kf = odometry.keyframes().back();
      KeyFrameInput in;
      in.t_ns = kf.t_ns;
      in.odo_body = kf.T_w_l * T_l_b;
      in.T_prev_this = kf.T_prev_this;
      in.information = kf.information;
      if (prior) in.prior_T_w_l = prior->T_w_l[i];
      in.odometry.assign(odom_traj.begin() + static_cast<std::ptrdiff_t>(odometry_from),
                         odom_traj.end());
      odometry_from = odom_traj.empty() ? 0 : odom_traj.size() - 1;
      store.Put(static_cast<int>(kf_inputs.size()), kf.points);
      kf_inputs.push_back(in);
      keyframe_scan.push_back(i);
      backend.Push(std::move(in));
    }
    scan_keyframes.push_back(static_cast<int>(kf_inputs.size()));
    if (progress) {
      Progress p;
      p.scans_done = i + 1;
      p.scans_total = n_scans;
      p.keyframes = static_cast<int>(kf_inputs.size());
      p.loops = backend.loops();
      p.elapsed_s = Seconds(t_start);
      progress(p);
    }
  }
  backend.Drain();
  if (result.skipped_scans > 0) {
    const frontend::OdometryWarnings& w = odometry.warnings();
    char text[320];
    std::snprintf(text, sizeof(text),
                  "%d scans skipped by the front end: %d without finite points in range, %d with "
                  "too few points, %d not increasing in time, %d failed registrations, %d "
                  "implausible jumps",
                  result.skipped_scans, w.no_finite_points, w.too_few_points,
                  w.stamp_not_increasing, w.registration_failed, w.implausible_jump);
    result.notes.push_back(text);
  }
  std::vector<double> scan_backend_s(scan_frontend_s.size(), 0.0);
  for (size_t k = 0; k < backend.seconds().size(); ++k) {
    scan_backend_s[keyframe_scan[k]] = backend.seconds()[k];
  }
  const int n_kf = main.graph().NumKeyFrames();
  if (n_kf < 2) {
    std::string why;
    for (const auto& [reason, count] : skipped.count) {
      why += (why.empty() ? " (skipped: " : ", ") + reason + " " + std::to_string(count);
    }
    if (!why.empty()) why += ")";
    throw Error("fusemap run: " + std::to_string(n_kf) + " key frame(s) from " +
                std::to_string(n_scans) + " scans" + why + "; nothing to map");
  }
  main.Finish();
  for (const std::string& n : main.notes()) result.notes.push_back(n);
  // Every front-end reason (zeros included), then the run's own checks and the reader's.
  for (const auto& [reason, count] : odometry.warnings().ByReason()) {
    result.skipped_scans_by_reason[reason] = count;
  }
  for (const auto& [reason, count] : log.skipped_scans_by_reason) {
    result.skipped_scans_by_reason[reason] += static_cast<int>(count);
  }
  for (const auto& [reason, first] : skipped.first_scan) {
    if (ScanFaultReason(reason)) result.skipped_scans_by_reason[reason] += skipped.count[reason];
    result.notes.push_back(skipped.Note(reason, log.scans[first].path));
  }
  result.scans = n_scans;
  result.segments = odometry.warnings().segments;
  result.recovered_scans = odometry.warnings().recovered;
  if (result.skipped_scans * 20 > static_cast<int>(n_scans)) {
    std::string why;
    for (const auto& [reason, count] : result.skipped_scans_by_reason) {
      if (count > 0) why += (why.empty() ? "" : ", ") + reason + " " + std::to_string(count);
    }
    result.notes.push_back("the front end skipped " + std::to_string(result.skipped_scans) +
                           " of " + std::to_string(n_scans) + " scans (more than 5 %): " + why);
  }
  if (result.segments > 1) {
    result.notes.push_back("tracking was lost and restarted " +
                           std::to_string(result.segments - 1) +
                           " time(s): each new segment starts at the predicted pose");
  }
  result.keyframes = n_kf;
  result.loops = main.loops();
  result.gnss_factors = main.gnss_factors();
  result.imu_factors = main.imu_factors();
  result.wheel_factors = main.wheel_factors();
  result.odometry_factors = main.odometry_factors();
  result.solves = main.solves();
  result.backend_time_s = main.time_s();

  // Outputs.
  const auto t_outputs = Clock::now();
  const std::vector<StampedPose> kf_traj = main.Trajectory();
  WriteRunFiles(partial, config, kf_traj, odom_traj, T_b_l, store, main.g2o(),
                TimingCsv(scan_frontend_s, scan_backend_s, scan_keyframes), &result);
  result.output_time_s = Seconds(t_outputs);
  const auto t_evaluation = Clock::now();
  EvaluateRun(log, truth, !reference.empty(), kf_traj, odom_traj, partial, &result);

  result.evaluation_time_s = Seconds(t_evaluation);
  // The ablation: the same key frames replayed into one back end per factor subset.
  if (options.ablation) {
    result.ablation = RunAblation(ctx, main, kf_traj, kf_inputs, truth, partial);
  }
  result.time_s = Seconds(t_start);
  for (const double t : scan_frontend_s) result.frontend_time_s += t;

  const nlohmann::json j =
      RunReport(result, main, store.stats(), ctx.has_gt, reference_format, options.ablation);
  WriteText(partial / "report.json", j.dump(2) + "\n");
  // The manifest before the report step (which checks the files against it) and again after it,
  // with what that step added (report.html, plots/).
  WriteManifest(partial.string(), result.run_id);
  if (options.before_commit) options.before_commit(partial.string());
  WriteManifest(partial.string(), result.run_id);
  Commit(partial, fs::path(out_dir));
  return result;
}

}  // namespace fusemap::pipeline
