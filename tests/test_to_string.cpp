// Tests of the to_string() style shared by every pfollow header: each enumerator of each enum maps
// to its own identifier-shaped, distinct name; a value past the last enumerator maps to "Unknown".
#include <catch2/catch.hpp>

#include <cctype>
#include <cstring>
#include <set>
#include <string>
#include <type_traits>

#include "pfollow/body_model.hpp"
#include "pfollow/clothing_regions.hpp"
#include "pfollow/clut_tracker.hpp"
#include "pfollow/depth_frame.hpp"
#include "pfollow/depth_people.hpp"
#include "pfollow/detail/simd.hpp"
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
#include "pfollow/steering_serial.hpp"
#include "pfollow/stereo_follower.hpp"
#include "pfollow/target_identifier.hpp"
#include "pfollow/triangulation.hpp"
#include "pfollow/wheel_speed_loop.hpp"

namespace {

// True for a PascalCase identifier: an upper-case letter, then letters and digits.
bool is_pascal_identifier(const char* s) {
  if (s == nullptr || !std::isupper(static_cast<unsigned char>(s[0]))) return false;
  for (const char* c = s; *c != 0; ++c)
    if (!std::isalnum(static_cast<unsigned char>(*c))) return false;
  return true;
}

// Checks every value of E from 0 to last: a PascalCase name, not "Unknown", all distinct; and
// last + 1 is "Unknown" (so `last` really is the last enumerator).
template <typename E>
void check_names(E last, const char* enum_name) {
  static_assert(noexcept(pfollow::to_string(last)));
  static_assert(std::is_same_v<decltype(pfollow::to_string(last)), const char*>);
  INFO(enum_name);
  using U = std::underlying_type_t<E>;
  const auto n = static_cast<long long>(static_cast<U>(last));
  std::set<std::string> seen;
  for (long long i = 0; i <= n; ++i) {
    const char* s = pfollow::to_string(static_cast<E>(static_cast<U>(i)));
    INFO("value " << i << ": " << (s ? s : "(null)"));
    CHECK(is_pascal_identifier(s));
    CHECK(std::strcmp(s, "Unknown") != 0);
    CHECK(seen.insert(s).second);
  }
  CHECK(std::strcmp(pfollow::to_string(static_cast<E>(static_cast<U>(n + 1))), "Unknown") == 0);
}

}  // namespace

#define PFOLLOW_CHECK_NAMES(E, Last)                                          \
  do {                                                                        \
    static_assert(pfollow::to_string(pfollow::E::Last)[0] != 0, "constexpr"); \
    CHECK(std::string(pfollow::to_string(pfollow::E::Last)) == #Last);        \
    check_names(pfollow::E::Last, #E);                                        \
  } while (false)

TEST_CASE("Every to_string(enum) gives each enumerator its distinct identifier", "[to_string]") {
  PFOLLOW_CHECK_NAMES(BodyLength, ShoulderWidth);
  PFOLLOW_CHECK_NAMES(LengthStatus, OutOfRange);
  PFOLLOW_CHECK_NAMES(BodyModelError, InvalidLengthConfig);
  PFOLLOW_CHECK_NAMES(BodyScoreStatus, NoLengthAvailable);
  PFOLLOW_CHECK_NAMES(BodySampleStatus, Subsampled);
  PFOLLOW_CHECK_NAMES(BodyFitStatus, TooFewSamples);
  PFOLLOW_CHECK_NAMES(ArmChain, ShoulderElbowHand);
  PFOLLOW_CHECK_NAMES(LegEnd, Foot);
  PFOLLOW_CHECK_NAMES(SidePolicy, PreferRight);
  PFOLLOW_CHECK_NAMES(BodySide, Both);
  PFOLLOW_CHECK_NAMES(Bone, HipWidth);
  PFOLLOW_CHECK_NAMES(SequenceMatch, Mixture);
  PFOLLOW_CHECK_NAMES(SequenceMatchStatus, NoCommonLength);
  PFOLLOW_CHECK_NAMES(BufferPolicy, StopWhenFull);
  PFOLLOW_CHECK_NAMES(ClothingRegionError, InvalidTrouserMarginY);
  PFOLLOW_CHECK_NAMES(ClothingRegionStatus, OutsideImage);
  PFOLLOW_CHECK_NAMES(RegionMaskStatus, NoPixels);
  PFOLLOW_CHECK_NAMES(ClutConfigError, InvalidModelUpdate);
  PFOLLOW_CHECK_NAMES(ClutModel, Discriminative);
  PFOLLOW_CHECK_NAMES(ClutSegmentStatus, InvalidMask);
  PFOLLOW_CHECK_NAMES(ClutMoments, Centroid);
  PFOLLOW_CHECK_NAMES(ClutLearnStatus, NotDiscriminative);
  PFOLLOW_CHECK_NAMES(ClutTrackStatus, Ambiguous);
  PFOLLOW_CHECK_NAMES(BodyIndexConvention, KinectV2);
  PFOLLOW_CHECK_NAMES(DepthConfigError, InvalidBodyIndexConvention);
  PFOLLOW_CHECK_NAMES(PlayerSegmentStatus, InvalidMask);
  PFOLLOW_CHECK_NAMES(ClosestDepthStatus, NoValidDepth);
  PFOLLOW_CHECK_NAMES(DepthPeopleConfigError, InvalidTracking);
  PFOLLOW_CHECK_NAMES(DepthPeopleStatus, InvalidLabels);
  PFOLLOW_CHECK_NAMES(SimdIsa, Avx512);
  PFOLLOW_CHECK_NAMES(KernelFamily, HsIntersection);
  PFOLLOW_CHECK_NAMES(SimdKernel, Sse41);
  PFOLLOW_CHECK_NAMES(LostTargetPolicy, Search);
  PFOLLOW_CHECK_NAMES(FollowConfigError, InvalidSearch);
  PFOLLOW_CHECK_NAMES(FollowState, InvalidTime);
  PFOLLOW_CHECK_NAMES(FopdtError, NegativeDelay);
  PFOLLOW_CHECK_NAMES(HsWeighting, Epanechnikov);
  PFOLLOW_CHECK_NAMES(HsBrightness, MedianValue);
  PFOLLOW_CHECK_NAMES(HsConfigError, InvalidToneStrength);
  PFOLLOW_CHECK_NAMES(HsHistogramStatus, NoPixels);
  PFOLLOW_CHECK_NAMES(HsIntersectionStatus, InvalidHistogram);
  PFOLLOW_CHECK_NAMES(ClothingSimilarityStatus, InvalidWeights);
  PFOLLOW_CHECK_NAMES(PixelFormat, Bgr8);
  PFOLLOW_CHECK_NAMES(IdentificationStatus, NonFiniteResult);
  PFOLLOW_CHECK_NAMES(IdentificationConfigError, InvalidRcond);
  PFOLLOW_CHECK_NAMES(PidConfigError, NonFiniteTransfer);
  PFOLLOW_CHECK_NAMES(PidStatus, NonFiniteResult);
  PFOLLOW_CHECK_NAMES(AntiWindup, BackCalculation);
  PFOLLOW_CHECK_NAMES(ProportionalOn, SetpointWeighted);
  PFOLLOW_CHECK_NAMES(DerivativeOn, Error);
  PFOLLOW_CHECK_NAMES(PidAction, Reverse);
  PFOLLOW_CHECK_NAMES(TuningRule, ImcPid);
  PFOLLOW_CHECK_NAMES(ClosedLoopStatus, NonFiniteMetric);
  PFOLLOW_CHECK_NAMES(StepReference, FinalValue);
  PFOLLOW_CHECK_NAMES(CalibrationError, InvalidMinMeasuredNodes);
  PFOLLOW_CHECK_NAMES(CalibrationCommandKind, Failed);
  PFOLLOW_CHECK_NAMES(CalibrationPhase, Failed);
  PFOLLOW_CHECK_NAMES(NodeOutcome, Skipped);
  PFOLLOW_CHECK_NAMES(CalibrationFailure, TooFewNodesMeasured);
  PFOLLOW_CHECK_NAMES(VisitOrder, RowMajor);
  PFOLLOW_CHECK_NAMES(LutError, NoMeasuredNode);
  PFOLLOW_CHECK_NAMES(LutStatus, NotConverged);
  PFOLLOW_CHECK_NAMES(PtuTrackerConfigError, InvalidSearch);
  PFOLLOW_CHECK_NAMES(PtuTrackStatus, InvalidImage);
  PFOLLOW_CHECK_NAMES(PtuSearchPhase, GaveUp);
  PFOLLOW_CHECK_NAMES(RgbdFollowerConfigError, InvalidImageSize);
  PFOLLOW_CHECK_NAMES(RgbdFollowerMode, Following);
  PFOLLOW_CHECK_NAMES(RgbdStepStatus, DepthFailed);
  PFOLLOW_CHECK_NAMES(Joint, FootRight);
  PFOLLOW_CHECK_NAMES(TrackingState, Tracked);
  PFOLLOW_CHECK_NAMES(KinectV2Joint, ThumbRight);
  PFOLLOW_CHECK_NAMES(Nite2Joint, RightFoot);
  PFOLLOW_CHECK_NAMES(SteeringCommand, Stop);
  PFOLLOW_CHECK_NAMES(SteeringReason, TargetRight);
  PFOLLOW_CHECK_NAMES(ImageThird, Right);
  PFOLLOW_CHECK_NAMES(DistanceBand, Far);
  PFOLLOW_CHECK_NAMES(SteeringError, InvalidObstacleMargin);
  PFOLLOW_CHECK_NAMES(SerialDecodeStatus, ExtraBytes);
  PFOLLOW_CHECK_NAMES(TargetShape, Flat);
  PFOLLOW_CHECK_NAMES(StereoConfigError, InvalidRightCamera);
  PFOLLOW_CHECK_NAMES(StereoStatus, TriangulationFailed);
  PFOLLOW_CHECK_NAMES(SingleCuePolicy, Reject);
  PFOLLOW_CHECK_NAMES(CueSet, Both);
  PFOLLOW_CHECK_NAMES(TargetIdentifierError, InvalidExclusion);
  PFOLLOW_CHECK_NAMES(SampleStatus, NotSampling);
  PFOLLOW_CHECK_NAMES(SamplingStatus, TooFewBodySamples);
  PFOLLOW_CHECK_NAMES(IdentifyStatus, InvalidInput);
  PFOLLOW_CHECK_NAMES(IdentityState, Reacquired);
  PFOLLOW_CHECK_NAMES(CandidateVerdict, SeenWithTarget);
  PFOLLOW_CHECK_NAMES(TriangulationStatus, Underflow);
  PFOLLOW_CHECK_NAMES(WheelLoopConfigError, InvalidFeedForward);
  PFOLLOW_CHECK_NAMES(WheelLoopStatus, Rejected);
}

TEST_CASE("to_string gives the enumerator's identifier exactly", "[to_string]") {
  CHECK(std::string(pfollow::to_string(pfollow::PidConfigError::InvalidKp)) == "InvalidKp");
  CHECK(std::string(pfollow::to_string(pfollow::LutError::InvalidGridStep)) == "InvalidGridStep");
  CHECK(std::string(pfollow::to_string(pfollow::CalibrationPhase::CollectingNodes)) ==
        "CollectingNodes");
  CHECK(std::string(pfollow::to_string(pfollow::SimdIsa::Avx512)) == "Avx512");
  CHECK(std::string(pfollow::to_string(pfollow::Joint::HipCenter)) == "HipCenter");
  CHECK(std::string(pfollow::to_string(pfollow::AntiWindup::BackCalculation)) == "BackCalculation");
  CHECK(std::string(pfollow::to_string(pfollow::PixelFormat::Rgb8)) == "Rgb8");
  CHECK(std::string(pfollow::to_string(pfollow::KinectV2Joint::SpineShoulder)) == "SpineShoulder");
}
