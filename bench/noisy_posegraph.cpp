// Writes a large-noise pose graph (large_noise_graph.h) made from a standard one, seeded.
//
//   noisy_posegraph [IN.g2o [OUT.g2o]] [--rot-sigma 0.05] [--trans-sigma 0.1] [--seed 1]
// Defaults: sphere2500 from the data folder, written to /tmp/sphere2500-large-noise.g2o.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "fusemap/io/g2o.h"
#include "large_noise_graph.h"

using namespace fusemap;

int main(int argc, char** argv) {
  bench::LargeNoiseOptions o;
  std::vector<std::string> files;
  for (int a = 1; a < argc; ++a) {
    if (!std::strcmp(argv[a], "--rot-sigma") && a + 1 < argc) {
      o.rot_sigma = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--trans-sigma") && a + 1 < argc) {
      o.trans_sigma = std::atof(argv[++a]);
    } else if (!std::strcmp(argv[a], "--seed") && a + 1 < argc) {
      o.seed = static_cast<unsigned>(std::atoi(argv[++a]));
    } else {
      files.emplace_back(argv[a]);
    }
  }
  if (files.empty()) files.push_back(std::string(FUSEMAP_DATA_DIR) + "/posegraph/sphere2500.g2o");
  if (files.size() < 2) files.emplace_back("/tmp/sphere2500-large-noise.g2o");
  try {
    const PoseGraph noisy = bench::MakeLargeNoiseGraph(ReadG2o(files[0]), o);
    WriteG2o(files[1], noisy);
    std::printf(
        "%s: %zu vertices, %zu edges, rotation sigma %g rad, translation sigma %g m, seed "
        "%u, initial chi2 %.6g\n",
        files[1].c_str(), noisy.vertices.size(), noisy.edges.size(), o.rot_sigma, o.trans_sigma,
        o.seed, PoseGraphChi2(noisy));
  } catch (const std::exception& e) {
    std::printf("noisy_posegraph: %s\n", e.what());
    return 1;
  }
  return 0;
}
