#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "bind/detail/stages.h"
#include "core/error.h"
#include "core/rigid_alignment.h"

namespace mofrag::bind::detail {

namespace {

// The neutral frame the user gave, checked: inside the take, every marker seen.
std::int64_t given_neutral(const Take& take, const std::string& take_name, std::int64_t neutral,
                           const std::vector<int>& all_rows) {
    if (neutral >= take.frame_count())
        throw UsageError("--neutral-frame " + std::to_string(neutral) + " is outside the take (0.." +
                         std::to_string(take.frame_count() - 1) + ")");
    if (!all_valid(take.frames[static_cast<size_t>(neutral)], all_rows)) {
        std::string bad;
        const MarkerFrame& f = take.frames[static_cast<size_t>(neutral)];
        for (int i : all_rows)
            if (!f.valid(i)) bad += (bad.empty() ? "" : ", ") + take.layout[i].name;
        throw FormatError(take_name, "neutral frame " + std::to_string(take.first_frame + neutral) +
                                         " has no position for marker(s) " + bad + " (choose another --neutral-frame)");
    }
    return neutral;
}

// The frames nearest the median face (a tenth of them, at most 60) posed onto the chosen
// one (candidate `best`) and averaged, so that one frame's noise is not bound.
void average_nearest(const Take& take, const std::vector<size_t>& cand, size_t best,
                     const std::vector<Positions>& aligned, const Positions& med, const std::vector<int>& pose_rows,
                     const std::vector<int>& all_rows, NeutralFace& nf) {
    std::vector<size_t> near(aligned.size());
    std::iota(near.begin(), near.end(), 0);
    std::vector<double> dm(aligned.size());
    for (size_t k = 0; k < aligned.size(); ++k) dm[k] = (aligned[k] - med).rowwise().squaredNorm().mean();
    std::sort(near.begin(), near.end(), [&](size_t a, size_t c) { return dm[a] < dm[c]; });
    near.resize(std::clamp<size_t>(aligned.size() / 10, 1, 60));
    const MarkerFrame& f0 = take.frames[cand[best]];
    const Positions target = rows_of(f0, pose_rows);
    Positions sum = Positions::Zero(take.layout.size(), 3);
    int used_frames = 0;
    for (size_t k : near) {
        const MarkerFrame& f = take.frames[cand[k]];
        const auto T = rigid_alignment(rows_of(f, pose_rows), target);
        if (!T) continue;
        for (int i : all_rows) sum.row(i) += (*T * Eigen::Vector3d(f.P.row(i).transpose())).transpose();
        ++used_frames;
    }
    nf.averaged = f0;
    if (used_frames > 0)
        for (int i : all_rows) nf.averaged.P.row(i) = sum.row(i) / used_frames;
    nf.frames_averaged = used_frames;
}

}  // namespace

NeutralFace neutral_face(const Take& take, const std::string& take_name, const BindOptions& o, const MarkerSets& ms,
                         BindResult& r, const std::function<void(const std::string&)>& say) {
    NeutralFace out;
    const std::vector<int>& all_rows = ms.seen_rows;
    if (o.neutral_frame) {
        out.frame = given_neutral(take, take_name, *o.neutral_frame, all_rows);
        r.neutral_note = "frame " + std::to_string(take.first_frame + out.frame) + " (given)";
        return out;
    }
    say("bind: choosing the neutral frame");
    std::vector<size_t> cand;
    for (size_t k : sample_frames(take.frames.size(), 3000))
        if (all_valid(take.frames[k], all_rows)) cand.push_back(k);
    if (cand.empty())
        throw FormatError(take_name, "no frame has every marker (give --neutral-frame and a take with one)");
    // Frames posed onto the first candidate by the jig (or all markers), then the frame
    // nearest the per-marker median shape.
    const std::vector<int>& pose_rows = ms.jig.size() >= 3 ? ms.jig : all_rows;
    const Positions ref = rows_of(take.frames[cand[0]], pose_rows);
    std::vector<Positions> aligned;
    for (size_t k : cand) {
        const auto T = rigid_alignment(rows_of(take.frames[k], pose_rows), ref);
        Positions P = rows_of(take.frames[k], ms.face_rows);
        if (T) P = ((T->linear() * P.transpose()).colwise() + T->translation()).transpose();
        aligned.push_back(P);
    }
    Positions med(static_cast<Eigen::Index>(ms.face_rows.size()), 3);
    std::vector<double> col(aligned.size());
    for (Eigen::Index i = 0; i < med.rows(); ++i)
        for (int c = 0; c < 3; ++c) {
            for (size_t k = 0; k < aligned.size(); ++k) col[k] = aligned[k](i, c);
            med(i, c) = median(col);
        }
    double bd = INFINITY;
    size_t best = 0;
    for (size_t k = 0; k < aligned.size(); ++k) {
        const double d = (aligned[k] - med).rowwise().squaredNorm().mean();
        if (d < bd) {
            bd = d;
            best = k;
        }
    }
    out.frame = static_cast<std::int64_t>(cand[best]);
    average_nearest(take, cand, best, aligned, med, pose_rows, all_rows, out);
    r.neutral_note = "frame " + std::to_string(take.first_frame + out.frame) +
                     fmt(" (every marker seen, %.2f mm RMS from the median face of %.0f frames; ", std::sqrt(bd),
                         static_cast<double>(cand.size())) +
                     std::to_string(out.frames_averaged) + " frames nearest it averaged)";
    return out;
}

}  // namespace mofrag::bind::detail
