// Fuzz target: the PTU look-up-table calibration state machine (pfollow/ptu_calibration.hpp) on a
// small grid, driven by a linear camera whose PTU may lag, stick or report garbage and whose blob
// may vanish or jump. Invariants: every MoveTo target is finite and inside the configured limits;
// the machine finishes or fails within its documented frame budgets (no hang); Finished gives a
// valid LUT with at least min_measured_nodes measured nodes and finite queries; Failed names why.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "fuzz/fuzz_input.hpp"
#include "pfollow/ptu_calibration.hpp"

namespace {

template <typename T>
void run(pfollow::fuzz::FuzzInput& in) {
  using pfollow::fuzz::require;
  pfollow::LutCalibrationConfig<T> c;
  c.grid = {in.int_in(2, 60), in.int_in(2, 50), in.int_in(5, 30)};
  c.frames_to_average = in.int_in(1, 4);
  c.reference_frames = in.int_in(1, 6);
  c.settle_frames = in.int_in(-1, 3);
  c.max_iterations_per_node = in.int_in(0, 6);
  c.max_frames_per_node = in.int_in(1, 40);
  c.move_timeout_frames = in.int_in(0, 12);
  c.max_lost_frames = in.int_in(-1, 4);
  c.max_setup_frames = in.int_in(1, 400);
  c.min_measured_nodes = in.int_in(0, 8);
  c.border_margin_px = static_cast<T>(in.int_in(0, 6));
  c.refine_with_jacobian = in.byte() % 2 != 0;
  c.order = static_cast<pfollow::VisitOrder>(in.byte() % 2);
  if (in.byte() % 4 == 0) c.node_tolerance_px = in.scalar<T>();
  if (in.byte() % 4 == 0) c.position_tolerance_rad = in.scalar<T>();
  if (in.byte() % 4 == 0) c.pan_min_rad = in.scalar<T>(), c.pan_max_rad = in.scalar<T>();
  if (in.byte() % 4 == 0) c.initial_probe_step_rad = in.scalar<T>();
  if (in.byte() % 4 == 0) c.min_probe_displacement_px = in.scalar<T>();
  auto cal = pfollow::LutCalibration<T>::create(c);
  require(cal.has_value() == (c.validate() == pfollow::CalibrationError::Ok), "create iff valid");
  if (!cal) return;

  // The camera: blob pixel = centre + f (target - pose) in pan and tilt, f px/rad.
  const double f = 100.0 + 40.0 * (in.byte() % 8);
  const double tp = 0.002 * (in.int_in(-50, 50)), tt = 0.002 * (in.int_in(-20, 20));
  const int lag = in.int_in(0, 3);  // frames until the PTU reaches a command
  double pan = 0, tilt = 0, cmd_pan = 0, cmd_tilt = 0;
  int since_cmd = 0;
  const long long budget =
      static_cast<long long>(c.max_setup_frames) +
      static_cast<long long>(c.grid.node_count()) * (c.max_frames_per_node + 1) + 8;
  long long frames = 0;
  for (; frames <= budget; ++frames) {
    if (++since_cmd > lag) pan = cmd_pan, tilt = cmd_tilt;
    pfollow::CalibrationFrame<T> fr;
    const double u = c.grid.centre_u() + f * (tp - pan), v = c.grid.centre_v() + f * (tilt - tt);
    if (u >= 0 && v >= 0 && u <= c.grid.image_width - 1 && v <= c.grid.image_height - 1)
      fr.blob = pfollow::BlobCentroid<T>{static_cast<T>(u), static_cast<T>(v)};
    fr.current = {static_cast<T>(pan), static_cast<T>(tilt)};
    switch (in.empty() ? 0 : in.byte() % 16) {  // faults
      case 1:
        fr.blob.reset();
        break;
      case 2:
        fr.current.pan_rad = in.scalar<T>();
        break;
      case 3:
        fr.blob = pfollow::BlobCentroid<T>{in.scalar<T>(), in.scalar<T>()};
        break;
      case 4:
        since_cmd = -100;
        break;  // stuck for a while
      default:
        break;
    }
    const auto cmd = cal->step(fr);
    if (cmd.kind == pfollow::CalibrationCommandKind::MoveTo) {
      require(cmd.target.finite(), "MoveTo finite");
      require(cmd.target.pan_rad >= c.pan_min_rad && cmd.target.pan_rad <= c.pan_max_rad &&
                  cmd.target.tilt_rad >= c.tilt_min_rad && cmd.target.tilt_rad <= c.tilt_max_rad,
              "MoveTo inside the limits");
      cmd_pan = static_cast<double>(cmd.target.pan_rad),
      cmd_tilt = static_cast<double>(cmd.target.tilt_rad);
      since_cmd = std::min(since_cmd, 0);
    }
    if (cmd.kind == pfollow::CalibrationCommandKind::Finished) {
      const auto r = cal->result();
      require(r.has_value(), "Finished has a result");
      require(r->lut.data().validate() == pfollow::LutError::Ok, "valid LUT");
      require(r->counts.measured >= c.min_measured_nodes, "enough nodes measured");
      require(r->reference.finite(), "finite reference");
      for (int k = 0; k < 8; ++k) {
        const auto q =
            r->lut.lookup(static_cast<T>(c.grid.image_width - 1) * static_cast<T>(k) / T(7),
                          static_cast<T>(c.grid.image_height - 1) * static_cast<T>(7 - k) / T(7));
        require(!q.ok() || q.delta.finite(), "Ok lookup finite");
      }
      return;
    }
    if (cmd.kind == pfollow::CalibrationCommandKind::Failed) {
      require(cal->failure() != pfollow::CalibrationFailure::None, "Failed names why");
      require(!cal->result().has_value(), "no result when failed");
      return;
    }
  }
  require(false, "finished or failed within the frame budgets");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pfollow::fuzz::float_or_double(
      data, size, [](auto scalar, pfollow::fuzz::FuzzInput& in) { run<decltype(scalar)>(in); });
}
