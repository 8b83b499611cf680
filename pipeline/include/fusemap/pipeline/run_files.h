// The files one run owns in its output folder. Every run writes manifest.json beside its
// outputs: its run id and each file it wrote (path relative to the folder, size, CRC-32). The
// next run into the same folder removes exactly those files before it moves its own into place,
// so a folder never mixes two runs, and files a user put there stay. `fusemap report` checks every
// file it reads against the manifest of the run report.json names.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace fusemap::pipeline {

/// The manifest's file name in an output folder.
inline constexpr const char* kManifestName = "manifest.json";

/// A run id unique on this machine: the UTC start time, the process id and a counter
/// ("20261217T191502Z-4242-1"). It names a run; no result depends on it.
std::string NewRunId();

/// CRC-32 (the zlib / PNG polynomial) of a file's bytes. Throws InputError when unreadable.
uint32_t FileCrc32(const std::string& path);

struct ManifestEntry {
  std::string path;  ///< relative to the output folder, '/'-separated
  uint64_t bytes = 0;
  uint32_t crc32 = 0;
};

/// Writes `dir`/manifest.json listing every regular file below `dir` (but the manifest itself),
/// sorted by path, under `run_id`. Throws InputError when it cannot be written.
std::vector<ManifestEntry> WriteManifest(const std::string& dir, const std::string& run_id);

/// Removes from `out_dir` the files its manifest lists, the manifest itself, and the folders
/// that are left empty by that; entries that point outside the folder are ignored. Returns
/// false (and removes nothing) when `out_dir` holds no readable manifest.
bool RemovePreviousRun(const std::string& out_dir);

}  // namespace fusemap::pipeline
