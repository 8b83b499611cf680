// The fusemap command line on inputs that once hung it, crashed it, passed as results holding
// NaN or as "converged" empty graphs: each now ends with exit code 2 and one line naming the
// problem on stderr.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <std_msgs/String.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_support.h"

namespace fusemap {
namespace {

namespace fs = std::filesystem;

struct CliRun {
  int code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class Scratch {
 public:
  Scratch() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("fusemap_cli_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::string Write(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ / name, std::ios::binary) << text;
    return (dir_ / name).string();
  }
  fs::path Path(const std::string& name) const { return dir_ / name; }

  // `fusemap ARGS` under a 60 s timeout (exit 124 when it hangs).
  CliRun Fusemap(const std::string& args) const {
    const fs::path out = dir_ / "cli.out", err = dir_ / "cli.err";
    const std::string cmd = "timeout 60 " + std::string(FUSEMAP_CLI) + " " + args + " > '" +
                            out.string() + "' 2> '" + err.string() + "'";
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

 private:
  fs::path dir_;
};

int Lines(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// Exit code 2, exactly one line on stderr starting "fusemap: error: " and holding `says`.
void ExpectRefused(const CliRun& r, const std::string& says, const std::string& what) {
  EXPECT_EQ(r.code, 2) << what << "\n" << r.out << r.err;
  EXPECT_EQ(Lines(r.err), 1) << what << "\n" << r.err;
  EXPECT_EQ(r.err.rfind("fusemap: error: ", 0), 0u) << what << "\n" << r.err;
  EXPECT_NE(r.err.find(says), std::string::npos) << what << "\n" << r.err;
}

const char* kTum4 = "1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n3.0 1 1 0 0 0 0 1\n4.0 0 1 1 0 0 0 1\n";

TEST(CliBadInput, EvalHugeRpeDeltaIsRefusedAtOnce) {
  const Scratch s;
  const std::string t = s.Write("t.txt", kTum4);
  for (const char* delta : {"1e18", "2e19", "1e308"}) {
    for (const char* unit : {"frames", "m"}) {
      const CliRun r = s.Fusemap("eval --ref " + t + " --est " + t + " --rpe-delta " + delta +
                                 " --rpe-unit " + unit);
      ExpectRefused(r, "gives no pose pair", std::string(delta) + " " + unit);
    }
  }
}

TEST(CliBadInput, EvalRefusesOverflowingPosesAndQuaternionsNamingTheFile) {
  const Scratch s;
  const std::string t = s.Write("t.txt", kTum4);
  const std::string q = s.Write("q.txt", std::string(kTum4) + "5.0 0 0 0 1e200 1e200 0 0\n");
  ExpectRefused(s.Fusemap("eval --ref " + t + " --est " + q), "q.txt:5: quaternion", "1e200 q");
  const std::string p = s.Write("p.txt", std::string(kTum4) + "5.0 1e308 0 0 0 0 0 1\n");
  ExpectRefused(s.Fusemap("eval --ref " + t + " --est " + p), "p.txt:5", "1e308 position");
  ExpectRefused(s.Fusemap("eval --ref " + p + " --est " + t), "p.txt:5", "1e308 reference");
}

// A short IMU log and ground truth in EuRoC form: at rest, level, for one second at 200 Hz.
struct ImuFiles {
  std::string imu, gt;
};
ImuFiles WriteImuFiles(const Scratch& s, const std::string& gyro_x_at_100) {
  std::ostringstream imu, gt;
  imu << "#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z\n";
  gt << "#timestamp,p_x,p_y,p_z,q_w,q_x,q_y,q_z,v_x,v_y,v_z,bw_x,bw_y,bw_z,ba_x,ba_y,ba_z\n";
  for (int k = 0; k <= 200; ++k) {
    const long long t = 1000000000LL + 5000000LL * k;
    imu << t << "," << (k == 100 ? gyro_x_at_100 : "0") << ",0,0,0,0,9.81\n";
    gt << t << ",0,0,0,1,0,0,0,0,0,0,0,0,0,0,0,0\n";
  }
  return {s.Write("imu.csv", imu.str()), s.Write("gt.csv", gt.str())};
}

TEST(CliBadInput, ImuCheckNeverReportsNaNAndChecksItsOptions) {
  const Scratch s;
  const ImuFiles good = WriteImuFiles(s, "0");
  const std::string files = "imu-check --imu " + good.imu + " --gt " + good.gt;
  const CliRun ok = s.Fusemap(files + " --json");
  ASSERT_EQ(ok.code, 0) << ok.out << ok.err;
  EXPECT_EQ(ok.out.find("null"), std::string::npos) << ok.out;
  struct Case {
    std::string args, says;
  };
  const Case cases[] = {
      {" --acc-random-walk 1e308", "--acc-random-walk"},
      {" --acc-noise -1", "--acc-noise"},
      {" --acc-noise nan", "--acc-noise"},
      {" --gyro-noise 0", "--gyro-noise"},
      {" --max-gap 0", "--max-gap"},
      {" --max-gap -1", "--max-gap"},
      {" --max-gap nan", "--max-gap"},
      {" --window nan", "window"},
  };
  for (const Case& c : cases) ExpectRefused(s.Fusemap(files + c.args), c.says, c.args);
  for (const char* json : {"", " --json"}) {
    const ImuFiles bad = WriteImuFiles(s, "1e308");
    const CliRun r = s.Fusemap("imu-check --imu " + bad.imu + " --gt " + bad.gt + json);
    ExpectRefused(r, "imu.csv:", std::string("gyro 1e308") + json);
    EXPECT_EQ(r.out.find("nan"), std::string::npos) << r.out;
  }
}

TEST(CliBadInput, ImuCheckNoiseYamlOfTheWrongShape) {
  const Scratch s;
  const ImuFiles good = WriteImuFiles(s, "0");
  const std::string files = "imu-check --imu " + good.imu + " --gt " + good.gt + " --noise ";
  ExpectRefused(s.Fusemap(files + s.Write("scalar.yaml", "42\n")), "scalar.yaml", "scalar");
  ExpectRefused(s.Fusemap(files + s.Write("list.yaml", "- 1\n- 2\n")), "list.yaml", "list");
  ExpectRefused(s.Fusemap(files + s.Path("").string()), "", "folder");
}

TEST(CliBadInput, FolderAsConfigIsRefused) {
  const Scratch s;
  fs::create_directories(s.Path("conf"));
  const std::string conf = s.Path("conf").string();
  ExpectRefused(s.Fusemap("sim --out " + s.Path("sim").string() + " --config " + conf), conf,
                "sim");
  EXPECT_FALSE(fs::exists(s.Path("sim")));
  ExpectRefused(s.Fusemap("run " + s.Path("nothing").string() + " --out " + s.Path("run").string() +
                          " --config " + conf + " --quiet"),
                conf, "run");
  EXPECT_FALSE(fs::exists(s.Path("run")));
}

TEST(CliBadInput, DuplicatedSectionsAndSecondDocumentsAreRefused) {
  const Scratch s;
  const std::string dup = s.Write("dup.yaml", "gnss:\n  rate_hz: 1\ngnss:\n  rate_hz: 2\n");
  ExpectRefused(s.Fusemap("run " + s.Path("x").string() + " --out " + s.Path("o").string() +
                          " --config " + dup + " --quiet"),
                "gnss", "pipeline duplicate");
  const std::string two = s.Write("two.yaml", "gnss:\n  rate_hz: 1\n---\ngnss:\n  rate_hz: 2\n");
  ExpectRefused(s.Fusemap("run " + s.Path("x").string() + " --out " + s.Path("o").string() +
                          " --config " + two + " --quiet"),
                "document", "pipeline two documents");
  const std::string sdup = s.Write("sdup.yaml", "seed: 1\nseed: 2\n");
  ExpectRefused(s.Fusemap("sim --out " + s.Path("sim").string() + " --config " + sdup), "seed",
                "sim duplicate");
  const std::string stwo = s.Write("stwo.yaml", "seed: 1\n---\nseed: 2\n");
  ExpectRefused(s.Fusemap("sim --out " + s.Path("sim").string() + " --config " + stwo), "document",
                "sim two documents");
}

TEST(CliBadInput, BagInfoWithAnInvalidUtf8TopicName) {
  const Scratch s;
  const fs::path bag = s.Path("bad_topic.bag");
  {
    rosbag::Bag b(bag.string(), rosbag::bagmode::Write);
    std_msgs::String m;
    m.data = "x";
    b.write("/odd\xff/topic", ros::Time(1000.0), m);
    b.write("/odd\xff/topic", ros::Time(1001.0), m);
  }
  const CliRun text = s.Fusemap("bag-info " + bag.string());
  EXPECT_EQ(text.code, 0) << text.err;
  ExpectRefused(s.Fusemap("bag-info --json " + bag.string()), "UTF-8", "json");
}

TEST(CliBadInput, DegenerateGraphsAreNotConverged) {
  const Scratch s;
  const std::string v = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n";
  const struct {
    std::string name, text, says;
  } cases[] = {
      {"empty.g2o", "", "no vertices"},
      {"comments.g2o", "# nothing\n\n# here\n", "no vertices"},
      {"one.g2o", v, "no edges"},
      {"noedges.g2o", v + "VERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n", "no edges"},
  };
  for (const auto& c : cases) {
    const std::string path = s.Write(c.name, c.text);
    ExpectRefused(s.Fusemap("posegraph " + path + " --json"), c.name + ": " + c.says, c.name);
  }
}

TEST(CliBadInput, OptionRangeErrorsAreOneLineAndExitCode2) {
  const Scratch s;
  const std::string t = s.Write("t.txt", kTum4);
  for (const std::string& args :
       {"eval --ref " + t + " --est " + t + " --rpe-delta abc", "posegraph " + t + " --threads x",
        "eval --ref " + t, std::string("nosuchcommand")}) {
    const CliRun r = s.Fusemap(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.err;
    EXPECT_EQ(Lines(r.err), 1) << args << "\n" << r.err;
    EXPECT_EQ(r.err.rfind("fusemap: error: ", 0), 0u) << args << "\n" << r.err;
  }
  EXPECT_EQ(s.Fusemap("--help").code, 0);
  EXPECT_EQ(s.Fusemap("eval --help").code, 0);
}

}  // namespace
}  // namespace fusemap
