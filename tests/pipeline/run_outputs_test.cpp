// What one run leaves in its output folder: exactly its own files (a second run into the same
// folder removes the first one's, a user's files stay), and which scans it skipped and why.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/pipeline/config.h"
#include "fusemap/pipeline/run.h"
#include "fusemap/pipeline/run_files.h"
#include "fusemap/sim/kitti_writer.h"
#include "fusemap/sim/simulate.h"
#include "pipeline_test_util.h"
#include "sim_test_util.h"

namespace fusemap::pipeline {
namespace {

namespace fs = std::filesystem;

fs::path Fresh(const std::string& name) { return test::TempDir("fusemap_outputs_test", name); }

// ~100 m round two blocks, written once per process.
const std::string& Drive() {
  static const std::string drive = test::WriteLoopDrive(100.0, Fresh("drive"));
  return drive;
}

using test::ReadJson;

// Every regular file below `dir`, relative, '/'-separated.
std::set<std::string> Files(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.is_regular_file()) out.insert(e.path().lexically_relative(dir).generic_string());
  }
  return out;
}

TEST(RunOutputs, SecondRunIntoAFolderLeavesExactlyItsOwnFiles) {
  const fs::path out = Fresh("two_runs");
  PipelineConfig c;
  c.input.max_scans = 40;
  RunOptions first;
  first.ablation = true;
  first.before_commit = [](const std::string& dir) {  // as `fusemap run` makes its page
    std::ofstream(fs::path(dir) / "report.html") << "<html></html>";
    fs::create_directories(fs::path(dir) / "plots");
    std::ofstream(fs::path(dir) / "plots" / "trajectory.png") << "png";
  };
  const RunResult a = RunPipeline(c, Drive(), out.string(), {}, first);
  const std::set<std::string> files_a = Files(out);
  ASSERT_TRUE(files_a.count("ablation/all.tum"));
  ASSERT_TRUE(files_a.count("report.html"));
  // A user's files, beside the outputs and inside one of their folders.
  std::ofstream(out / "my notes.txt") << "mine";
  std::ofstream(out / "ablation" / "mine.csv") << "mine";

  c.factors.gnss = false;  // other options, fewer outputs: no ablation, no page
  const RunResult b = RunPipeline(c, Drive(), out.string());
  EXPECT_NE(a.run_id, b.run_id);
  const nlohmann::json report = ReadJson(out / "report.json");
  const nlohmann::json manifest = ReadJson(out / kManifestName);
  EXPECT_EQ(report.at("run_id"), b.run_id);
  EXPECT_EQ(manifest.at("run_id"), b.run_id);
  std::set<std::string> listed = {kManifestName};
  for (const auto& f : manifest.at("files")) listed.insert(f.at("path").get<std::string>());
  std::set<std::string> want = listed;
  want.insert("my notes.txt");
  want.insert("ablation/mine.csv");
  EXPECT_EQ(Files(out), want);
  EXPECT_FALSE(listed.count("report.html"));
  EXPECT_FALSE(listed.count("ablation/all.tum"));
  EXPECT_FALSE(fs::exists(out / "plots"));  // emptied, so removed
  EXPECT_FALSE(report.contains("ablation"));
  // The manifest's sizes and checksums are the files'.
  for (const auto& f : manifest.at("files")) {
    const fs::path p = out / f.at("path").get<std::string>();
    EXPECT_EQ(fs::file_size(p), f.at("bytes").get<uint64_t>()) << p;
    EXPECT_EQ(FileCrc32(p.string()), f.at("crc32").get<uint32_t>()) << p;
  }
}

TEST(RunOutputs, ManifestEntriesOutsideTheFolderAreIgnored) {
  const fs::path root = Fresh("outside");
  const fs::path out = root / "out";
  fs::create_directories(out);
  std::ofstream(root / "precious.txt") << "keep";
  std::ofstream(out / "old.tum") << "x";
  std::ofstream(out / kManifestName)
      << R"({"run_id": "r", "files": [{"path": "../precious.txt"}, {"path": "/etc/hostname"},
      {"path": "old.tum"}]})";
  EXPECT_TRUE(RemovePreviousRun(out.string()));
  EXPECT_TRUE(fs::exists(root / "precious.txt"));
  EXPECT_FALSE(fs::exists(out / "old.tum"));
  EXPECT_FALSE(fs::exists(out / kManifestName));
  EXPECT_FALSE(RemovePreviousRun(out.string()));  // no manifest: nothing to remove
}

TEST(RunOutputs, BackEndThrowingMidDriveFailsTheRunWithItsError) {
  // The front end may be waiting on a full queue when the back end fails: it must be released,
  // and the run must end with the back end's own error and no complete report.
  for (const bool threaded : {true, false}) {
    PipelineConfig c;
    c.input.max_scans = 60;
    c.backend.threaded = threaded;
    RunOptions o;
    int reached = -1;
    o.before_backend_keyframe = [&reached](int k) {
      reached = k;
      if (k == 4) throw NumericError("back end failed at key frame 4");
    };
    const fs::path out = Fresh(threaded ? "backend_fails" : "backend_fails_inline");
    try {
      RunPipeline(c, Drive(), out.string(), {}, o);
      ADD_FAILURE() << "no error, threaded " << threaded;
    } catch (const NumericError& e) {
      EXPECT_NE(std::string(e.what()).find("key frame 4"), std::string::npos) << e.what();
    }
    EXPECT_EQ(reached, 4);  // nothing after the failure
    EXPECT_FALSE(fs::exists(out / "report.json"));
    EXPECT_FALSE(fs::exists(out / "keyframes.tum"));
  }
}

// A copy of the drive (with its date folder, which holds the calibration).
fs::path CopyDrive(const std::string& name) {
  const fs::path date = Fresh(name) / "date";
  fs::copy(fs::path(Drive()).parent_path(), date, fs::copy_options::recursive);
  return date / fs::path(Drive()).filename();
}

std::vector<fs::path> ScanFiles(const fs::path& drive) {
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(drive / "velodyne_points" / "data")) {
    scans.push_back(e.path());
  }
  std::sort(scans.begin(), scans.end());
  return scans;
}

TEST(RunOutputs, CorruptAndMissingScansAreSkippedWithTheirReason) {
  PipelineConfig c;
  c.input.max_scans = 60;
  c.factors.gnss = false;  // the lidar's own accuracy decides
  const RunResult clean = RunPipeline(c, Drive(), Fresh("clean_out").string());

  const fs::path drive = CopyDrive("corrupt");
  const std::vector<fs::path> scans = ScanFiles(drive);
  ASSERT_GT(scans.size(), 62u);
  {  // random bytes of the same size in scan 30 (seeded)
    const uintmax_t size = fs::file_size(scans[30]);
    std::mt19937 rng(5);
    std::ofstream f(scans[30], std::ios::binary | std::ios::trunc);
    for (uintmax_t i = 0; i < size; i += 4) {
      const uint32_t w = rng();
      f.write(reinterpret_cast<const char*>(&w), 4);
    }
  }
  fs::remove(scans[45]);
  c.input.max_scans = 59;  // the same 60 frames, one without its file
  const fs::path out = Fresh("corrupt_out");
  const RunResult r = RunPipeline(c, drive.string(), out.string());
  EXPECT_EQ(r.skipped_scans_by_reason.at("beyond_sensor_range"), 1);
  EXPECT_EQ(r.skipped_scans_by_reason.at("missing_file"), 1);
  const nlohmann::json j = ReadJson(out / "report.json");
  EXPECT_EQ(j.at("skipped_scans_by_reason").at("beyond_sensor_range"), 1);
  EXPECT_EQ(j.at("skipped_scans_by_reason").at("missing_file"), 1);
  const std::string notes = j.at("notes").dump();
  EXPECT_NE(notes.find(scans[30].filename().string()), std::string::npos) << notes;
  EXPECT_NE(notes.find("have no scan file (frames 45)"), std::string::npos) << notes;
  // Skipping the corrupt scan keeps the accuracy of the clean run (measured: equal to 1 mm).
  ASSERT_TRUE(clean.keyframes_error.available && r.keyframes_error.available);
  std::printf("key frames APE: clean %.4f m, corrupt scan skipped %.4f m\n",
              clean.keyframes_error.ape_rmse_se3, r.keyframes_error.ape_rmse_se3);
  EXPECT_LT(r.keyframes_error.ape_rmse_se3, 1.5 * clean.keyframes_error.ape_rmse_se3 + 0.01);
}

}  // namespace
}  // namespace fusemap::pipeline
