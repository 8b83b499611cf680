#include "ablation_stage.h"

#include <string>

#include "evaluation_stage.h"
#include "fusemap/io/trajectory_io.h"
#include "output_stage.h"

namespace fusemap::pipeline {

std::vector<AblationRow> AblationVariants() {
  auto row = [](const char* name, const char* slug, bool loop, bool imu, bool wheel, bool gnss) {
    AblationRow r;
    r.name = name;
    r.slug = slug;
    r.requested.prior = true;
    r.requested.lidar = true;
    r.requested.loop = loop;
    r.requested.imu = imu;
    r.requested.wheel = wheel;
    r.requested.gnss = gnss;
    return r;
  };
  return {row("lidar odometry", "lidar", false, false, false, false),
          row("+ loops", "loops", true, false, false, false),
          row("+ IMU", "imu", true, true, false, false),
          row("+ IMU + encoder", "imu_encoder", true, true, true, false),
          row("+ GNSS", "gnss", true, false, false, true),
          row("all", "all", true, true, true, true)};
}

std::vector<AblationRow> RunAblation(const SessionContext& ctx, const GraphSession& main,
                                     const std::vector<StampedPose>& main_trajectory,
                                     const std::vector<KeyFrameInput>& keyframes,
                                     const std::vector<StampedPose>& truth,
                                     const std::filesystem::path& partial) {
  std::vector<AblationRow> rows;
  const FactorSwitches main_used = main.use();
  std::filesystem::create_directories(partial / "ablation");
  for (AblationRow row : AblationVariants()) {
    row.used = ctx.Available(row.requested);
    std::vector<StampedPose> traj;
    std::vector<std::string> notes;  // the rows' notes stay out of the report
    if (SameFactors(row.used, main_used)) {
      traj = main_trajectory;
      row.loops = main.loops();
      row.solves = static_cast<int>(main.solves().size());
      row.time_s = main.time_s();
      row.consistency = main.consistency();
    } else {
      GraphSession s(ctx, row.requested);
      for (const KeyFrameInput& in : keyframes) s.AddKeyFrame(in);
      s.Finish();
      traj = s.Trajectory();
      row.loops = s.loops();
      row.solves = static_cast<int>(s.solves().size());
      row.time_s = s.time_s();
      row.consistency = s.consistency();
    }
    WriteTumTrajectory((partial / "ablation" / (row.slug + ".tum")).string(),
                       TrajectoryFromStampedPoses(traj, row.slug));
    const Evaluated ev = Evaluate(truth, traj, &notes, "ablation " + row.name);
    row.keyframes_error = ev.errors;
    if (!ev.table.empty()) {
      WriteText(partial / "ablation" / (row.slug + "_errors.csv"), ev.table);
    }
    rows.push_back(row);
  }
  return rows;
}

}  // namespace fusemap::pipeline
