// track_video: pfollow's colour tracker ([P1]'s CLUT segmenter, pfollow/clut_tracker.hpp) on a
// video file or an image folder, beside the obvious OpenCV trackers (hue-saturation ratio
// back-projection + cv::meanShift, and cv::CamShift) and the first box held still.
//
// The person's box on the first frame comes from --box, from a keyframe label file (--labels:
// "frame,x,y,w,h", interpolated in between; examples/data/vtest_labels/) or from an OTB-style
// folder (--otb DIR: DIR/groundtruth_rect.txt and DIR/img/). The tracker learns on the box's torso
// window (torso_window()) against a ring around the box. With ground truth it prints, per tracker,
// the OTB figures: precision at 20 px, mean centre error and success AUC
// (common/tracking_eval.hpp), and pfollow's confident misses (Tracking with confidence >= 0.5 but
// more than 50 px off). Writes per-frame CSVs (box, status, confidence) to --out and, with
// --annotate DIR, every frame as a PNG with the boxes drawn.
// Exit codes: 0 done, 2 bad options or unreadable input, 1 an output cannot be written.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/options.hpp"
#include "common/track_sequence.hpp"
#include "common/tracking_eval.hpp"

namespace {

namespace fs = std::filesystem;
namespace ex = pfollow::examples;

struct Options {
  std::string video, images, otb, labels, out_dir = ".", annotate_dir;
  std::optional<ex::EvalBox> box;
  int first = -1;  // -1: the first labelled frame (or 0)
  int last = -1;   // -1: the last labelled frame (or the end)
  std::string model = "discriminative";
};

void usage() {
  std::printf(
      "usage: track_video (--video FILE | --images DIR | --otb DIR) [--box X,Y,W,H | --labels "
      "FILE]\n"
      "                   [--first N] [--last N] [--out DIR] [--annotate DIR]\n"
      "                   [--model discriminative|paper]\n"
      "  --video FILE     a video OpenCV can read (e.g. ../shared/data/vtest.avi)\n"
      "  --images DIR     the image files of DIR in name order\n"
      "  --otb DIR        DIR/img/ frames and DIR/groundtruth_rect.txt (x,y,w,h per frame)\n"
      "  --box X,Y,W,H    the person's box on the first frame (px, top-left corner and size)\n"
      "  --labels FILE    keyframe CSV frame,x,y,w,h (interpolated) as ground truth\n"
      "  --first / --last frame range (default: the labelled range, else the whole input)\n"
      "  --out DIR        pfollow.csv, opencv_ratio_meanshift.csv, opencv_camshift.csv (default "
      ".)\n"
      "  --annotate DIR   every frame as DIR/frame_NNNNN.png with the boxes\n"
      "  --model M        discriminative (default) or paper (paper 1's table, fixed size)\n");
}

int fail(const std::string& msg, int code = 2) {
  std::fprintf(stderr, "track_video: %s\n", msg.c_str());
  return code;
}

std::optional<ex::EvalBox> parse_box(const std::string& s) {
  const auto v = ex::detail::numbers_of(s);
  if (!v || v->size() != 4) return std::nullopt;
  const ex::EvalBox b{(*v)[0], (*v)[1], (*v)[2], (*v)[3]};
  if (!b.valid()) return std::nullopt;
  return b;
}

std::optional<int> parse_int(const std::string& s) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < 0 || v > 100000000) return std::nullopt;
  return static_cast<int>(v);
}

std::vector<std::string> image_files(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (ext == ".jpg" || ext == ".jpeg" || ext == ".png" || ext == ".bmp")
      out.push_back(e.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void print_scores(const char* name, const ex::TrackingScores& s) {
  std::printf("  %-24s precision@20px %5.3f   mean centre error %7.1f px   success AUC %5.3f\n",
              name, s.precision_20px, s.mean_centre_error, s.success_auc);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  static const ex::cli::OptionParser parser(
      "track_video", "The CLUT tracker on a video (see usage()).", {},
      {{"video", "FILE", "a video file"},
       {"images", "DIR", "an image folder"},
       {"otb", "DIR", "an OTB sequence: groundtruth_rect.txt + img/"},
       {"labels", "FILE", "ground-truth boxes"},
       {"out", "DIR", "output folder"},
       {"annotate", "DIR", "annotated frames here"},
       {"model", "M", "discriminative or paper"},
       {"box", "X,Y,W,H", "the first frame's box"},
       {"first", "N", "first frame"},
       {"last", "N", "last frame"}});
  std::string error;
  const auto parsed = parser.parse(argc, argv, error);
  if (!parsed) return fail(error);
  if (parsed->help) {
    usage();
    return 0;
  }
  for (const auto& [name, val] : parsed->values) {
    const std::string opt = "--" + name;
    if (opt == "--video")
      o.video = val;
    else if (opt == "--images")
      o.images = val;
    else if (opt == "--otb")
      o.otb = val;
    else if (opt == "--labels")
      o.labels = val;
    else if (opt == "--out")
      o.out_dir = val;
    else if (opt == "--annotate")
      o.annotate_dir = val;
    else if (opt == "--model") {
      if (val != "discriminative" && val != "paper")
        return fail("--model: discriminative or paper, not " + val);
      o.model = val;
    } else if (opt == "--box") {
      o.box = parse_box(val);
      if (!o.box) return fail("--box: expected X,Y,W,H with W, H > 0: " + val);
    } else if (opt == "--first" || opt == "--last") {
      const auto v = parse_int(val);
      if (!v) return fail(opt + ": not a non-negative integer: " + val);
      (opt == "--first" ? o.first : o.last) = *v;
    }
  }
  const int sources = !o.video.empty() + !o.images.empty() + !o.otb.empty();
  if (sources != 1) return fail("give exactly one of --video, --images, --otb (--help)");

  // Ground truth.
  ex::BoxFile truth;
  if (!o.otb.empty()) {
    std::ifstream in(fs::path(o.otb) / "groundtruth_rect.txt");
    if (!in) return fail("cannot open " + (fs::path(o.otb) / "groundtruth_rect.txt").string());
    truth = ex::read_otb_boxes(in);
    if (!truth.ok()) return fail("groundtruth_rect.txt: " + truth.error);
    o.images = (fs::path(o.otb) / "img").string();
  } else if (!o.labels.empty()) {
    std::ifstream in(o.labels);
    if (!in) return fail("cannot open " + o.labels);
    truth = ex::read_keyframe_boxes(in);
    if (!truth.ok()) return fail(o.labels + ": " + truth.error);
  }
  const bool have_truth = !truth.boxes.empty();
  const int truth_last = truth.first_frame + static_cast<int>(truth.boxes.size()) - 1;
  if (o.first < 0) o.first = have_truth ? truth.first_frame : 0;
  if (o.last < 0) o.last = have_truth ? truth_last : 100000000;
  if (o.last < o.first) return fail("--last before --first");
  if (have_truth && (o.first < truth.first_frame || o.first > truth_last))
    return fail("--first " + std::to_string(o.first) + " has no ground-truth box");
  if (!o.box) {
    if (!have_truth) return fail("give the first box: --box, --labels or --otb");
    o.box = truth.boxes[static_cast<std::size_t>(o.first - truth.first_frame)];
  }

  // Frames.
  cv::VideoCapture cap;
  std::vector<std::string> files;
  if (!o.video.empty()) {
    if (!cap.open(o.video)) return fail("cannot open video " + o.video);
  } else {
    files = image_files(o.images);
    if (files.empty()) return fail("no image in " + o.images);
  }
  int index = 0;  // frame index of the next read
  std::string read_error;
  auto read_frame = [&](cv::Mat& f) {
    if (!o.video.empty()) return cap.read(f);
    if (index >= static_cast<int>(files.size())) return false;
    f = cv::imread(files[static_cast<std::size_t>(index)], cv::IMREAD_COLOR);
    if (f.empty()) read_error = "cannot read " + files[static_cast<std::size_t>(index)];
    return !f.empty();
  };
  cv::Mat skip;
  for (; index < o.first; ++index)
    if (!read_frame(skip)) return fail("the input ends before frame " + std::to_string(o.first));
  auto next = [&](cv::Mat& f) {
    if (index > o.last || !read_frame(f)) return false;
    ++index;
    return true;
  };

  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (!o.annotate_dir.empty()) fs::create_directories(o.annotate_dir, ec);
  std::vector<ex::EvalBox> gt;
  if (have_truth)
    for (int k = o.first; k <= std::min(o.last, truth_last); ++k)
      gt.push_back(truth.boxes[static_cast<std::size_t>(k - truth.first_frame)]);

  pfollow::ClutTrackerd::Config cfg;
  if (o.model == "paper") cfg = pfollow::ClutTrackerd::Config::paper();
  bool write_failed = false;
  auto annotate = [&](const cv::Mat& frame, std::size_t k, const ex::SequenceRun& run) {
    if (o.annotate_dir.empty()) return;
    cv::Mat a = frame.clone();
    if (k < gt.size()) cv::rectangle(a, ex::cv_rect(gt[k]), {0, 255, 0}, 1);
    cv::rectangle(a, ex::cv_rect(run.ratio_meanshift[k]), {255, 128, 0}, 1);
    cv::rectangle(a, ex::cv_rect(run.camshift[k]), {255, 0, 255}, 1);
    const ex::ClutFrame& p = run.pfollow[k];
    if (p.box.valid()) {
      const cv::Scalar c = p.status == pfollow::ClutTrackStatus::Tracking ? cv::Scalar(0, 0, 255)
                                                                          : cv::Scalar(0, 255, 255);
      cv::rectangle(a, ex::cv_rect(p.box), c, 2);
    }
    char text[128];
    std::snprintf(text, sizeof text, "%d %s %.2f", o.first + static_cast<int>(k),
                  pfollow::to_string(p.status), p.confidence);
    cv::putText(a, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 255}, 2);
    char name[64];
    std::snprintf(name, sizeof name, "frame_%05d.png", o.first + static_cast<int>(k));
    if (!cv::imwrite((fs::path(o.annotate_dir) / name).string(), a)) write_failed = true;
  };
  const std::size_t max_frames = static_cast<std::size_t>(o.last - o.first + 1);
  const ex::SequenceRun run = ex::run_sequence(next, *o.box, max_frames, cfg, annotate);
  if (!read_error.empty()) return fail(read_error);
  if (write_failed) return fail("cannot write the annotated frames to " + o.annotate_dir, 1);

  const auto& L = run.learned;
  std::printf("frames %d-%d (%zu), model %s: learning %s, window labelled %.0f %%, ring %.0f %%\n",
              o.first, o.first + static_cast<int>(run.pfollow.size()) - 1, run.pfollow.size(),
              o.model.c_str(), pfollow::to_string(L.status), 100 * L.window_target_share,
              100 * L.ring_target_share);

  // CSVs.
  {
    std::ofstream p(fs::path(o.out_dir) / "pfollow.csv");
    std::ofstream m(fs::path(o.out_dir) / "opencv_ratio_meanshift.csv");
    std::ofstream c(fs::path(o.out_dir) / "opencv_camshift.csv");
    if (!p || !m || !c) return fail("cannot write the CSVs to " + o.out_dir, 1);
    p << "frame,x,y,w,h,status,confidence,fill\n";
    m << "frame,x,y,w,h\n";
    c << "frame,x,y,w,h\n";
    for (std::size_t k = 0; k < run.pfollow.size(); ++k) {
      const int f = o.first + static_cast<int>(k);
      const auto& q = run.pfollow[k];
      p << f << ',' << q.box.x << ',' << q.box.y << ',' << q.box.w << ',' << q.box.h << ','
        << pfollow::to_string(q.status) << ',' << q.confidence << ',' << q.fill << '\n';
      const auto& a = run.ratio_meanshift[k];
      m << f << ',' << a.x << ',' << a.y << ',' << a.w << ',' << a.h << '\n';
      const auto& b = run.camshift[k];
      c << f << ',' << b.x << ',' << b.y << ',' << b.w << ',' << b.h << '\n';
    }
    if (!p || !m || !c) return fail("cannot write the CSVs to " + o.out_dir, 1);
  }

  std::size_t tracking = 0;
  for (const auto& q : run.pfollow) tracking += q.status == pfollow::ClutTrackStatus::Tracking;
  std::printf("pfollow: Tracking in %zu of %zu frames\n", tracking, run.pfollow.size());
  if (have_truth) {
    print_scores("pfollow", ex::score_tracking(ex::boxes_of(run.pfollow), gt));
    print_scores("OpenCV ratio meanShift", ex::score_tracking(run.ratio_meanshift, gt));
    print_scores("OpenCV CamShift", ex::score_tracking(run.camshift, gt));
    print_scores("first box held", ex::score_tracking(run.held, gt));
    std::printf("  pfollow confident misses (Tracking, confidence >= 0.5, > 50 px off): %zu\n",
                ex::confident_misses(run.pfollow, gt, 0.5, 50.0));
  }
  return 0;
}
