#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/marker_layout.h"
#include "synth/unit_database.h"

namespace mofrag::synth {

/// A generated corpus whose motion is known in closed form, for tests and benchmarks:
/// every phone has a fixed pose (seeded per phone name) reached at its middle, and the pose
/// eases (cosine) between phone middles and the boundary poses (mean of the neighbouring
/// phones' poses) as a function of progress through each phone. Sentences come
/// from the time-of-day grammar ("the time is now just after five past two in the morning")
/// spelled in the radio phone set.
struct SyntheticCorpusOptions {
    int sentences = 40;
    int markers = 12;             ///< markers; the first half lip_upper / lip_lower
    double rate_hz = 120;
    std::uint64_t seed = 1;
    double pose_scale_mm = 5;     ///< spread of the phone poses
    double noise_mm = 0;          ///< Gaussian noise added to X (the "captured" take)
    /// Choose sentences that add unseen diphones first (until every diphone of the grammar
    /// is covered or `sentences` are chosen), then random ones.
    bool cover_diphones = true;
};

/// The phones (radio set, with "pau" at both ends) of a grammar sentence.
std::vector<std::string> sentence_phones(const std::string& sentence);
/// Every sentence of the grammar (4 × 12 × 12 × 4 = 2304), in a fixed order.
std::vector<std::string> grammar_sentences();
/// The layout of the generated takes.
MarkerLayout synthetic_layout(int markers);
/// Pose of a phone: 3·markers values, mm.
Eigen::VectorXd phone_pose(const std::string& phone, int markers, double scale_mm, std::uint64_t seed);
/// The closed-form trajectory for phones with times: #frames × 3·markers (frames at n / rate).
Eigen::MatrixXd phone_trajectory(const std::vector<PhoneSegment>& phones, int frames, double rate_hz,
                                 int markers, double scale_mm, std::uint64_t seed);
/// One take of `sentence` with seeded phone durations (55–160 ms, pauses 150–300 ms).
CorpusTake synthetic_take(const std::string& name, const std::string& sentence, const SyntheticCorpusOptions& o,
                          std::uint64_t take_seed);
/// `o.sentences` takes of grammar sentences chosen with o.seed (names "s0000", …).
std::vector<CorpusTake> synthetic_corpus(const SyntheticCorpusOptions& o);

}  // namespace mofrag::synth
