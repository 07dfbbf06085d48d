/// @file
/// Reader of the MSR Action3D real-world skeleton release (W. Li, Z. Zhang, Z. Liu, CVPR Workshops
/// 2010) as pfollow::Skeleton frames, for evaluations on real data. The files are not part of the
/// project: point the reader at a local copy (its README gives the layout).
///
/// File `aAA_sSS_eEE_skeleton3D.txt`: rows `x y z c`, 20 rows per frame, in the order given by
/// kMsrToSdk's inverse; x, y, z in metres in the Kinect frame (x to the sensor's left, y up,
/// z forward); c a confidence in [0, 1]. Frames whose joints are all zero are skipped.
/// Decided state mapping: c >= 0.5 Tracked, otherwise Inferred (every row carries a position; the
/// pose estimator reports c = 0 for the joints it interpolates, e.g. ShoulderCenter and HipCenter
/// in about 90 % of the frames).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "pfollow/skeleton.hpp"

namespace pfollow::datasets {

/// sdk[k] = msr[kMsrToSdk[k]] (0-based), from the set's README.
inline constexpr std::array<std::size_t, kJointCount> kMsrToSdk = {
    6, 3, 2, 19, 0, 7, 9, 11, 1, 8, 10, 12, 4, 13, 15, 17, 5, 14, 16, 18};

/// One sequence: action, subject, execution (1-based, from the file name) and its frames.
struct MsrSequence {
  int action = 0, subject = 0, execution = 0;
  std::vector<Skeletond> frames;
};

/// Parses `aAA_sSS_eEE` from a file name; false when it does not match.
[[nodiscard]] inline bool parse_msr_name(const std::string& name, int& a, int& s, int& e) {
  return std::sscanf(name.c_str(), "a%d_s%d_e%d", &a, &s, &e) == 3;
}

/// Reads one sequence file; nullopt when it cannot be opened or its row count is not a multiple
/// of 20.
[[nodiscard]] inline std::optional<MsrSequence> read_msr_sequence(
    const std::filesystem::path& file) {
  MsrSequence seq;
  if (!parse_msr_name(file.filename().string(), seq.action, seq.subject, seq.execution))
    return std::nullopt;
  std::ifstream in(file);
  if (!in) return std::nullopt;
  std::vector<std::array<double, 4>> rows;
  std::array<double, 4> r{};
  while (in >> r[0] >> r[1] >> r[2] >> r[3]) rows.push_back(r);
  if (rows.size() % kJointCount != 0) return std::nullopt;
  for (std::size_t f = 0; f + kJointCount <= rows.size(); f += kJointCount) {
    bool any = false;
    for (std::size_t m = 0; m < kJointCount; ++m)
      any = any || rows[f + m][0] != 0 || rows[f + m][1] != 0 || rows[f + m][2] != 0;
    if (!any) continue;
    Skeletond s;
    for (std::size_t k = 0; k < kJointCount; ++k) {
      const auto& q = rows[f + kMsrToSdk[k]];
      s.joints[k].position_m = {q[0], q[1], q[2]};
      s.joints[k].state = q[3] >= 0.5 ? TrackingState::Tracked : TrackingState::Inferred;
    }
    seq.frames.push_back(s);
  }
  return seq;
}

/// Every sequence of `dir` (the folder holding `skeleton3D/`), sorted by file name; empty when
/// absent.
[[nodiscard]] inline std::vector<MsrSequence> read_msr_action3d(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir / "skeleton3D", ec))
    if (e.path().extension() == ".txt") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<MsrSequence> out;
  for (const auto& f : files)
    if (auto s = read_msr_sequence(f)) out.push_back(std::move(*s));
  return out;
}

/// The development data folder: $PFOLLOW_DATA_DIR, else `fallback`.
[[nodiscard]] inline std::filesystem::path data_dir(const char* fallback) {
  const char* env = std::getenv("PFOLLOW_DATA_DIR");
  return std::filesystem::path(env != nullptr && *env != '\0' ? env : fallback);
}

}  // namespace pfollow::datasets
