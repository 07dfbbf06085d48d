// eval_reid: re-identification on real development data, pfollow beside the textbook baselines.
//
//   eval_reid skeleton [--data DIR]   body lengths on MSR Action3D (10 people, two sessions)
//   eval_reid clothes  [--data DIR]   HS clothing histograms on PKU-Reid crops (37 people, 2
//   cameras)
//
// DIR is the folder holding msr-action3d-skeleton/ and pku-reid-dev/ (default $PFOLLOW_DATA_DIR,
// else ../shared/data next to the source tree). The sets are research data, not part of the
// project: nothing here is needed to build or test it.
//
// Skeleton protocol (the set's README): one BodyModelLearner per person from its first session
// (actions a01-a13, all frames), each probe = one sequence of the second session (a14-a20, 200
// sequences), ranked against the 10 models; rank-1 and rank-5 (chance 0.10 / 0.50). Baselines:
// nearest neighbour on the median (height, arm, shoulder width), and paper 2's model as printed
// (the first 100 frames, within-session sigma, mean per-frame P_B).
// Exit codes: 0 done, 2 bad options or data not found.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "datasets/msr_action3d.hpp"
#include "pfollow/body_model.hpp"

namespace {

using pfollow::BodyLength;
using pfollow::BodyLengthsd;
using pfollow::kBodyLengthCount;
using pfollow::Skeletond;

#ifndef PFOLLOW_EVAL_DEFAULT_DATA_DIR
#define PFOLLOW_EVAL_DEFAULT_DATA_DIR "../shared/data"
#endif

struct Ranks {
  std::size_t probes = 0, rank1 = 0, rank5 = 0;
  std::size_t true_accept = 0, false_accept = 0, impostors = 0;  // score > 0.5
  void add(const std::vector<double>& cost, std::size_t truth) {
    std::size_t better = 0;
    for (std::size_t g = 0; g < cost.size(); ++g)
      if (g != truth && (cost[g] < cost[truth])) ++better;
    ++probes;
    rank1 += better == 0 ? 1U : 0U;
    rank5 += better < 5 ? 1U : 0U;
  }
  void add_scores(const std::vector<double>& score, std::size_t truth) {
    for (std::size_t g = 0; g < score.size(); ++g) {
      if (g == truth) {
        true_accept += score[g] > 0.5 ? 1U : 0U;
      } else {
        false_accept += score[g] > 0.5 ? 1U : 0U;
        ++impostors;
      }
    }
  }
  [[nodiscard]] double tar() const {
    return probes ? static_cast<double>(true_accept) / static_cast<double>(probes) : 0;
  }
  [[nodiscard]] double far() const {
    return impostors ? static_cast<double>(false_accept) / static_cast<double>(impostors) : 0;
  }
  [[nodiscard]] double r1() const { return probes ? static_cast<double>(rank1) / static_cast<double>(probes) : 0; }
  [[nodiscard]] double r5() const { return probes ? static_cast<double>(rank5) / static_cast<double>(probes) : 0; }
};

// Median per length over frames (Ok lengths only).
std::array<double, kBodyLengthCount> medians(const std::vector<const Skeletond*>& frames,
                                             const pfollow::BodyLengthConfig& cfg) {
  std::array<double, kBodyLengthCount> out{};
  for (std::size_t i = 0; i < kBodyLengthCount; ++i) {
    std::vector<double> x;
    for (const Skeletond* s : frames) {
      const auto l = pfollow::measure_body_lengths(*s, cfg);
      if (l.lengths[i].ok()) x.push_back(l.lengths[i].length_m);
    }
    if (x.empty()) {
      out[i] = std::nan("");
      continue;
    }
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2), x.end());
    out[i] = x[x.size() / 2];
  }
  return out;
}

enum class Key { MeanFrameScore, MedianScore, MedianZ2 };
struct Method {
  std::string name;
  pfollow::BodyModelConfigd config;
  Key key = Key::MeanFrameScore;  // what of score_body_sequence() ranks
};

int run_skeleton(const std::filesystem::path& root) {
  const std::filesystem::path dir = root / "msr-action3d-skeleton";
  const std::vector<pfollow::datasets::MsrSequence> seqs = pfollow::datasets::read_msr_action3d(dir);
  if (seqs.empty()) {
    std::fprintf(stderr, "eval_reid: no MSR Action3D sequences under %s\n", dir.string().c_str());
    return 2;
  }
  std::map<int, std::size_t> subject_index;
  for (const auto& s : seqs)
    if (!s.frames.empty()) subject_index.emplace(s.subject, 0);
  std::size_t k = 0;
  for (auto& [subject, index] : subject_index) index = k++;
  const std::size_t people = subject_index.size();
  std::vector<std::vector<const Skeletond*>> gallery(people);
  std::vector<std::vector<std::vector<const Skeletond*>>> gallery_seqs(people);
  std::vector<std::pair<std::size_t, const pfollow::datasets::MsrSequence*>> probes;
  std::size_t frames = 0;
  for (const auto& s : seqs) {
    if (s.frames.empty()) continue;
    frames += s.frames.size();
    const std::size_t p = subject_index[s.subject];
    if (s.action <= 13) {
      std::vector<const Skeletond*> one;
      for (const auto& f : s.frames) {
        gallery[p].push_back(&f);
        one.push_back(&f);
      }
      gallery_seqs[p].push_back(std::move(one));
    } else {
      probes.emplace_back(p, &s);
    }
  }
  std::printf("MSR Action3D: %zu sequences, %zu frames, %zu people, %zu probes (a14-a20)\n", seqs.size(), frames,
              people, probes.size());

  // Lengths: Tracked joints (c >= 0.5) at quality 1; the torso joints are reported with c = 0 in
  // ~90 % of the frames (Inferred), so Height needs allow_inferred (at quality 0.5).
  pfollow::BodyLengthConfig lengths;
  lengths.allow_inferred = true;
  lengths.inferred_quality = 0.5;

  // Baseline: nearest neighbour on the medians.
  Ranks nn;
  std::vector<std::array<double, kBodyLengthCount>> gal_med(people);
  for (std::size_t p = 0; p < people; ++p) gal_med[p] = medians(gallery[p], lengths);
  for (const auto& [truth, seq] : probes) {
    std::vector<const Skeletond*> f;
    for (const auto& s : seq->frames) f.push_back(&s);
    const auto m = medians(f, lengths);
    std::vector<double> cost(people);
    for (std::size_t g = 0; g < people; ++g) {
      double d2 = 0;
      for (std::size_t i = 0; i < kBodyLengthCount; ++i)
        if (std::isfinite(m[i]) && std::isfinite(gal_med[g][i])) d2 += std::pow(m[i] - gal_med[g][i], 2);
      cost[g] = d2;
    }
    nn.add(cost, truth);
  }

  // Session spread learned from the gallery alone: per-sequence medians within the first session.
  std::vector<std::vector<BodyLengthsd>> per_seq(people);
  for (std::size_t p = 0; p < people; ++p)
    for (const auto& one : gallery_seqs[p]) {
      const auto m = medians(one, lengths);
      BodyLengthsd l;
      for (std::size_t i = 0; i < kBodyLengthCount; ++i)
        if (std::isfinite(m[i])) l.lengths[i] = {pfollow::LengthStatus::Ok, m[i], pfollow::BodySide::Both};
      per_seq[p].push_back(l);
    }
  const auto learned_session = pfollow::estimate_session_sigma(per_seq);

  std::vector<Method> methods;
  {
    Method paper{
        "paper 2 as printed: first 100 frames, within-session sigma, mean per-frame P_B", {}, Key::MeanFrameScore};
    paper.config.lengths = lengths;
    paper.config.buffer_policy = pfollow::BufferPolicy::StopWhenFull;
    paper.config.session_sigma_m = {0, 0, 0};
    methods.push_back(paper);
    Method res = paper;
    res.name = "+ reservoir (whole session, 100 kept)";
    res.config.buffer_policy = pfollow::BufferPolicy::Reservoir;
    methods.push_back(res);
    Method big = res;
    big.name = "+ reservoir of 1000";
    big.config.capacity = 1000;
    methods.push_back(big);
    Method ses = big;
    ses.name = "+ default session sigma (4 / 1.2 / 1.1 cm), mean per-frame P_B";
    ses.config.session_sigma_m = pfollow::BodyModelConfigd{}.session_sigma_m;
    methods.push_back(ses);
    Method seq = ses;
    seq.name = "  the same model, P_B of the sequence's median lengths";
    seq.key = Key::MedianScore;
    methods.push_back(seq);
    Method z2 = seq;
    z2.name = "  the same model, mean z^2 of the sequence's median lengths";
    z2.key = Key::MedianZ2;
    methods.push_back(z2);
    Method lrn = ses;
    lrn.name = "+ session sigma estimated from the gallery's sequences, mean per-frame P_B";
    lrn.config.session_sigma_m = learned_session;
    methods.push_back(lrn);
  }

  std::printf("session sigma estimated from gallery sequences (m): height %.4f arm %.4f shoulder %.4f\n",
              learned_session[0], learned_session[1], learned_session[2]);
  std::printf(
      "\nCross-session: gallery a01-a13, probe a14-a20. TAR / FAR: true person / impostor with\n"
      "P_B > 0.5 (the sequence-median P_B: is the score calibrated across sessions?)\n");
  std::printf("%-80s %7s %7s %6s %6s\n", "method", "rank-1", "rank-5", "TAR", "FAR");
  std::printf("%-80s %7.3f %7.3f %6s %6s\n", "baseline: nearest neighbour on median (height, arm, shoulder)", nn.r1(),
              nn.r5(), "-", "-");
  for (const Method& m : methods) {
    std::vector<pfollow::BodyModeld> models;
    for (std::size_t p = 0; p < people; ++p) {
      auto learner = pfollow::BodyModelLearnerd::create(m.config);
      if (!learner) {
        std::fprintf(stderr, "eval_reid: invalid config for %s\n", m.name.c_str());
        return 2;
      }
      for (const Skeletond* s : gallery[p]) static_cast<void>(learner->add(*s));
      const auto fit = learner->fit();
      models.push_back(fit.model);
    }
    Ranks r;
    for (const auto& [truth, seq] : probes) {
      std::vector<double> cost(people), calibrated(people);
      for (std::size_t g = 0; g < people; ++g) {
        const auto sc = pfollow::score_body_sequence(models[g], seq->frames.data(), seq->frames.size());
        calibrated[g] = sc.ok() ? sc.body.score : 0.0;
        switch (m.key) {
          case Key::MeanFrameScore: cost[g] = -sc.mean_frame_score; break;
          case Key::MedianScore: cost[g] = sc.ok() ? -sc.body.score : 1.0; break;
          case Key::MedianZ2: cost[g] = sc.ok() ? sc.body.mean_z2 : 1e300; break;
        }
      }
      r.add(cost, truth);
      r.add_scores(calibrated, truth);
    }
    std::printf("%-80s %7.3f %7.3f %6.3f %6.3f\n", m.name.c_str(), r.r1(), r.r5(), r.tar(), r.far());
  }
  return 0;
}

int run_clothes(const std::filesystem::path& root);

}  // namespace

int main(int argc, char** argv) {
  pfollow::examples::cli::ArgScanner args(argc, argv);
  std::string option, data;
  while (args.next_option(option)) {
    if (option == "--data") {
      if (!args.take_value(data)) {
        std::fprintf(stderr, "eval_reid: --data needs a value\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "eval_reid: unknown option %s\n", option.c_str());
      return 2;
    }
  }
  if (args.help()) {
    std::printf("usage: eval_reid skeleton|clothes [--data DIR]\n");
    return 0;
  }
  const std::filesystem::path root =
      data.empty() ? pfollow::datasets::data_dir(PFOLLOW_EVAL_DEFAULT_DATA_DIR) : std::filesystem::path(data);
  const auto& pos = args.positional();
  const std::string what = pos.empty() ? "skeleton" : pos[0];
  if (what == "skeleton") return run_skeleton(root);
  if (what == "clothes") return run_clothes(root);
  std::fprintf(stderr, "eval_reid: unknown command %s (skeleton or clothes)\n", what.c_str());
  return 2;
}

namespace {
int run_clothes(const std::filesystem::path& root) {
  std::fprintf(stderr, "eval_reid: clothes: not yet (data %s)\n", root.string().c_str());
  return 2;
}
}  // namespace
