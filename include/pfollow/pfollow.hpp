/// @file
/// Umbrella header: every core component (Eigen + the standard library only, no I/O).
/// OpenCV adapters are not included; see include/pfollow/opencv/.
#pragma once

#include "pfollow/body_model.hpp"
#include "pfollow/clothing_regions.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/depth_frame.hpp"
#include "pfollow/depth_people.hpp"
#include "pfollow/detail/simd.hpp"
#include "pfollow/diff_drive.hpp"
#include "pfollow/follow_controller.hpp"
#include "pfollow/fopdt_model.hpp"
#include "pfollow/hs_histogram.hpp"
#include "pfollow/image_view.hpp"
#include "pfollow/motor_identification.hpp"
#include "pfollow/pid.hpp"
#include "pfollow/pid_tuning.hpp"
#include "pfollow/ptu_calibration.hpp"
#include "pfollow/ptu_lut.hpp"
#include "pfollow/ptu_tracker.hpp"
#include "pfollow/rgbd_follower.hpp"
#include "pfollow/skeleton.hpp"
#include "pfollow/steering.hpp"
#include "pfollow/stereo_follower.hpp"
#include "pfollow/target_identifier.hpp"
#include "pfollow/triangulation.hpp"
#include "pfollow/wheel_speed_loop.hpp"
