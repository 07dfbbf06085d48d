/// @file
/// [P1]'s figures from the scenario results: the tables printed by stereo_follower, their CSV
/// files and plots (pointing residual maps, Table I, Fig. 9 and Fig. 10). Every write is checked
/// through OutputDir.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/output.hpp"
#include "common/plot.hpp"
#include "scenarios/stereo_scenarios.hpp"

namespace pfollow::examples {

/// The pointing-residual picture of one camera: three maps with u/v axes (px) and a 0 .. 10+ px
/// colour scale; `cell_px` is the maps' cell size.
inline bool write_residual_png(const CameraLutReport& rep, int cell_px, const std::string& path) {
  HeatMaps h;
  h.title = rep.name + ": pointing residual after one move from a level pose";
  h.x_label = "u (px)";
  h.y_label = "v (px)";
  h.value_label = "residual (px)";
  h.maps = {{"LUT centring_move", rep.map_centring},
            {"LUT lookup (paper)", rep.map_lookup},
            {"single gain", rep.map_gain}};
  h.x_extent = rep.map_centring.cols * cell_px, h.y_extent = rep.map_centring.rows * cell_px;
  h.v_min = 0, h.v_max = 10;
  return write_png(h, path);
}

/// Prints the calibration and pointing-residual tables; writes lut_residuals.csv and the maps.
inline void report_lut(OutputDir& out, const LutScenarioResult& r, int cell_px) {
  std::printf(
      "  camera        | nodes measured / skipped / lost / timed out | frames | theta_ref (deg) | "
      "wall (s)\n");
  for (const auto& rep : r.cameras) {
    const auto& c = rep.calibration.counts;
    std::printf(
        "  %-13s | %6d / %4d / %4d / %4d                 | %6lld | (%6.3f, %6.3f) | %6.1f\n",
        rep.name.c_str(), c.measured, c.skipped + c.outside_limits, c.blob_lost, c.timed_out,
        static_cast<long long>(rep.calibration.frames), rep.calibration.reference.pan_rad / kDeg,
        rep.calibration.reference.tilt_rad / kDeg, rep.wall_s);
  }
  std::printf(
      "\n  pointing residual after one move from a level pose, median / max over the image "
      "(px):\n");
  std::printf(
      "  camera        | LUT centring_move | LUT lookup (paper) | single proportional gain\n");
  TextFile csv(out, "lut_residuals.csv");
  csv.printf(
      "camera,method,median_px,max_px,cells,measured_nodes,frames,theta_ref_pan_deg,"
      "theta_ref_tilt_deg\n");
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& rep = r.cameras[i];
    std::printf("  %-13s | %6.2f / %6.2f   | %6.2f / %6.2f    | %6.2f / %6.2f\n", rep.name.c_str(),
                rep.lut_centring.median_px, rep.lut_centring.max_px, rep.lut_lookup.median_px,
                rep.lut_lookup.max_px, rep.single_gain.median_px, rep.single_gain.max_px);
    const std::pair<const char*, const ResidualStats*> rows[] = {
        {"lut_centring_move", &rep.lut_centring},
        {"lut_lookup", &rep.lut_lookup},
        {"single_gain", &rep.single_gain}};
    for (const auto& [m, s] : rows)
      csv.printf("%s,%s,%.4f,%.4f,%zu,%d,%lld,%.5f,%.5f\n", i == 0 ? "left" : "right", m,
                 s->median_px, s->max_px, s->n, rep.calibration.counts.measured,
                 static_cast<long long>(rep.calibration.frames),
                 rep.calibration.reference.pan_rad / kDeg,
                 rep.calibration.reference.tilt_rad / kDeg);
    const std::string png =
        std::string("pointing_residual_") + (i == 0 ? "left" : "right") + ".png";
    out.wrote(png, write_residual_png(rep, cell_px, out.path(png)));
  }
}

/// Prints Table I beside the paper's; writes distance_table.csv and distance_table.png.
inline void report_table(OutputDir& out, const DistanceTableResult& r) {
  std::printf(
      "  the flat sheet's centroid eccentricity corrected (triangulate_planar_target); "
      "'uncorrected' is\n  plain triangulate(), paper 1's method\n");
  std::printf(
      "  true (m) | mean (m)  error (m)  sd (m)   sd %% | uncorrected error (m) | paper: "
      "mean (m)  error (m)  sd (m)   sd %%\n");
  std::printf(
      "  ---------+------------------------------------+-----------------------+-----------"
      "---------------------------\n");
  TextFile csv(out, "distance_table.csv");
  csv.printf(
      "true_m,mean_m,sd_m,frames,failed_frames,uncorrected_mean_m,uncorrected_sd_m,paper_"
      "mean_m,paper_sd_m\n");
  Series ours{"pfollow (simulated)", {}, {}, {200, 80, 30}, true, 2};
  Series raw{"pfollow, uncorrected", {}, {}, {60, 160, 60}, true, 2};
  Series paper{"paper 1, Table I", {}, {}, {40, 40, 200}, true, 2};
  for (const auto& row : r.rows) {
    if (!row.error.empty()) {
      std::printf("  %8.1f | %s\n", row.true_m, row.error.c_str());
      continue;
    }
    const auto& e = row.estimate;
    std::printf("  %8.1f | %8.4f  %+8.4f  %6.4f  %5.2f |            %+8.4f   |", row.true_m, e.mean,
                e.mean - row.true_m, e.sd, 100 * e.sd / row.true_m,
                row.uncorrected.mean - row.true_m);
    if (row.paper)
      std::printf(" %15.4f  %+8.4f  %6.4f  %5.2f\n", row.paper->mean_m,
                  row.paper->mean_m - row.true_m, row.paper->sd_m,
                  100 * row.paper->sd_m / row.true_m);
    else
      std::printf("\n");
    csv.printf("%.2f,%.6f,%.6f,%zu,%d,%.6f,%.6f,%.4f,%.4f\n", row.true_m, e.mean, e.sd, e.n,
               row.frames_failed, row.uncorrected.mean, row.uncorrected.sd,
               row.paper ? row.paper->mean_m : std::nan(""),
               row.paper ? row.paper->sd_m : std::nan(""));
    ours.x.push_back(row.true_m), ours.y.push_back(e.mean - row.true_m);
    if (std::isfinite(row.uncorrected.mean))
      raw.x.push_back(row.true_m), raw.y.push_back(row.uncorrected.mean - row.true_m);
    if (row.paper) paper.x.push_back(row.true_m), paper.y.push_back(row.paper->mean_m - row.true_m);
  }
  Plot plot;
  plot.title = "Table I: mean distance error vs distance";
  plot.x_label = "true distance (m)";
  plot.y_label = "mean error (m)";
  plot.series = {ours, raw, paper};
  plot.hlines = {{0.0, "", {120, 120, 120}}};
  out.wrote("distance_table.png", write_png(plot, out.path("distance_table.png")));
}

/// Writes the follow trace (CSV) and the paper's Fig. 9 / Fig. 10 plots; prints the summary. Says
/// so when the run was too short for the statistics window.
inline void report_follow(OutputDir& out, const FollowStereoResult& r, const std::string& prefix) {
  TextFile csv(out, prefix + "_trace.csv");
  csv.printf(
      "t_s,true_distance_m,est_distance_m,true_bearing_rad,est_bearing_rad,robot_x_m,"
      "robot_y_m,robot_yaw_rad,person_x_m,person_y_m,v_mps,omega_rad_s,left_set_mps,"
      "right_set_mps,left_mps,right_mps,tracked_left,tracked_right\n");
  Series truth{"true distance", {}, {}, {30, 30, 200}, false, 2};
  Series est{"estimated (law of sines)", {}, {}, {200, 120, 30}, false, 1};
  Series robot{"robot", {}, {}, {200, 80, 30}, false, 2};
  Series person{"person", {}, {}, {30, 30, 200}, false, 2};
  for (const auto& q : r.trace) {
    csv.printf(
        "%.4f,%.5f,%.5f,%.6f,%.6f,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,"
        "%d\n",
        q.t_s, q.true_distance_m, q.est_distance_m, q.true_bearing_rad, q.est_bearing_rad,
        q.robot_x_m, q.robot_y_m, q.robot_yaw_rad, q.person_x_m, q.person_y_m, q.v_mps,
        q.omega_rad_s, q.left_set_mps, q.right_set_mps, q.left_mps, q.right_mps,
        q.tracked_left ? 1 : 0, q.tracked_right ? 1 : 0);
    truth.x.push_back(q.t_s), truth.y.push_back(100 * q.true_distance_m);
    est.x.push_back(q.t_s), est.y.push_back(100 * q.est_distance_m);
    robot.x.push_back(q.robot_x_m), robot.y.push_back(q.robot_y_m);
    person.x.push_back(q.person_x_m), person.y.push_back(q.person_y_m);
  }
  csv.close();
  if (!r.trace.empty()) {
    Plot fig10;
    fig10.title = "Distance to the person while following (paper 1, Fig. 10)";
    fig10.x_label = "time (s)";
    fig10.y_label = "distance (cm)";
    fig10.series = {truth, est};
    fig10.hlines = {
        {150.0, "set point 150 cm", {60, 160, 60}},
        {100 * FollowStereoResult::kPaperMeanM, "paper 1: mean 166.7 cm", {120, 120, 120}}};
    out.wrote(prefix + "_distance.png", write_png(fig10, out.path(prefix + "_distance.png")));
    Plot fig9;
    fig9.title = "Paths of the person and the robot in the hallway (paper 1, Fig. 9)";
    fig9.x_label = "x along the hallway (m)";
    fig9.y_label = "y (m)";
    fig9.series = {person, robot};
    fig9.y_min = -1.6, fig9.y_max = 1.6;
    fig9.hlines = {{1.6, "wall", {90, 90, 90}}, {-1.6, "wall", {90, 90, 90}}};
    out.wrote(prefix + "_paths.png", write_png(fig9, out.path(prefix + "_paths.png")));
  }
  if (!r.learning_view.empty()) {
    bool ok = false;
    try {
      ok = cv::imwrite(out.path(prefix + "_learning.jpg"), r.learning_view);
    } catch (const cv::Exception&) {
    }
    out.wrote(prefix + "_learning.jpg", ok);
  }
  const double end_s = r.trace.empty() ? 0.0 : r.trace.back().t_s;
  std::printf(
      "  run %s after %d frames (%.1f s simulated); triangulated estimate in %.1f %% of the "
      "frames\n",
      to_string(r.run.end), r.run.frames, end_s, 100 * r.tracked_fraction);
  std::printf("  robot travelled %.1f m\n", r.travelled_m);
  if (r.true_distance.n < 2) {
    std::printf(
        "  too little data for the following statistics: they start at t = %.0f s (the "
        "person walking, settled), the run ended at t = %.1f s\n",
        r.stats_from_s, end_s);
    return;
  }
  std::printf("  following distance (true, from the world), t = %.0f .. %.0f s:\n", r.stats_from_s,
              r.stats_to_s);
  std::printf("                 | mean (cm)  sd (cm) | set point (cm)\n");
  std::printf("  pfollow (sim)  | %9.1f  %7.1f | %6.1f\n", 100 * r.true_distance.mean,
              100 * r.true_distance.sd, 150.0);
  std::printf("  paper 1        | %9.1f  %7.1f | %6.1f\n", 100 * FollowStereoResult::kPaperMeanM,
              100 * FollowStereoResult::kPaperSdM, 150.0);
  if (r.estimate_error.n > 0)
    std::printf("  estimated - true distance: mean %+.1f cm, sd %.1f cm\n",
                100 * r.estimate_error.mean, 100 * r.estimate_error.sd);
}

}  // namespace pfollow::examples
