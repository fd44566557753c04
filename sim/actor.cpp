#include "sim/actor.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"

namespace mofrag::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double uniform(std::mt19937_64& rng, double a, double b) {
    return a + (b - a) * (static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0));
}

// Slow rigid head motion: per axis a sum of two sinusoids with seeded frequency and phase.
struct HeadPath {
    std::array<std::array<double, 6>, 6> p{};  // per axis: a1 f1 ph1 a2 f2 ph2
    Eigen::Vector3d pivot = Eigen::Vector3d::Zero();

    HeadPath(std::mt19937_64& rng, const HeadMotionOptions& o, const Eigen::Vector3d& pv) : pivot(pv) {
        for (int axis = 0; axis < 6; ++axis) {
            const double amp = axis < 3 ? o.rotation_deg * kPi / 180 : o.translation_mm;
            auto& q = p[static_cast<size_t>(axis)];
            q[0] = amp * uniform(rng, 0.35, 0.65);
            q[1] = uniform(rng, 0.08, 0.3);
            q[2] = uniform(rng, 0, 2 * kPi);
            q[3] = amp * uniform(rng, 0.1, 0.35);
            q[4] = uniform(rng, 0.3, 0.6);
            q[5] = uniform(rng, 0, 2 * kPi);
        }
    }
    double value(int axis, double t) const {
        const auto& q = p[static_cast<size_t>(axis)];
        return q[0] * std::sin(2 * kPi * q[1] * t + q[2]) + q[3] * std::sin(2 * kPi * q[4] * t + q[5]);
    }
    /// head space → capture space at time t.
    Eigen::Isometry3d pose(double t) const {
        const double pitch = value(0, t), yaw = value(1, t), roll = value(2, t);
        Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                                .toRotationMatrix();
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.linear() = R;
        T.translation() = pivot - R * pivot + Eigen::Vector3d(value(3, t), value(4, t), value(5, t));
        return T;
    }
    double yaw(double t) const { return value(1, t); }
};

bool bad(std::string* why, const std::string& m) {
    if (why) *why = m;
    return false;
}

}  // namespace

bool HeadMotionOptions::valid(std::string* why) const {
    if (!(rotation_deg >= 0 && rotation_deg <= 30)) return bad(why, "head rotation must be 0..30 degrees");
    if (!(translation_mm >= 0 && translation_mm <= 100)) return bad(why, "head translation must be 0..100 mm");
    return true;
}

bool CaptureOptions::valid(std::string* why) const {
    if (!(noise_mm >= 0 && noise_mm <= 10)) return bad(why, "noise must be 0..10 mm");
    if (!(spike_rate >= 0 && spike_rate <= 0.1)) return bad(why, "spike rate must be 0..0.1 per marker-frame");
    if (!(spike_mm >= 0 && spike_mm <= 1000)) return bad(why, "spike size must be 0..1000 mm");
    if (!(swap_rate >= 0 && swap_rate <= 0.1)) return bad(why, "swap rate must be 0..0.1 per marker-frame");
    if (!(gap_rate_hz >= 0 && gap_rate_hz <= 10)) return bad(why, "gap rate must be 0..10 per second");
    if (gap_min_frames < 1 || gap_max_frames < gap_min_frames)
        return bad(why, "gap lengths need 1 <= min <= max frames");
    if (!(turn_gap_gain >= 0 && turn_gap_gain <= 100)) return bad(why, "turn gap gain must be 0..100");
    return true;
}

bool ActorOptions::valid(std::string* why) const {
    if (!(rate_hz >= 10 && rate_hz <= 1000)) return bad(why, "frame rate must be 10..1000 Hz");
    return head.valid(why) && capture.valid(why) && articulation.valid(why);
}

Eigen::MatrixXd channel_to_shape_matrix(const FaceRig& rig) {
    const auto& ch = articulation_channels();
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(rig.shape_count(), static_cast<Eigen::Index>(ch.size()));
    auto channel = [&](const std::string& n) -> int {
        for (size_t c = 0; c < ch.size(); ++c)
            if (ch[c] == n) return static_cast<int>(c);
        return -1;
    };
    for (int s = 0; s < rig.shape_count(); ++s) {
        const std::string& n = rig.shape_names[static_cast<size_t>(s)];
        if (int c = channel(n); c >= 0) {
            M(s, c) = 1;
            continue;
        }
        const bool lr = n.size() > 2 && (n.ends_with("_L") || n.ends_with("_R"));
        if (lr) {
            if (int c = channel(n.substr(0, n.size() - 2)); c >= 0) M(s, c) = 1;
            continue;
        }
        int cl = channel(n + "_L"), cr = channel(n + "_R");
        if (cl >= 0 && cr >= 0) M(s, cl) = M(s, cr) = 0.5;
    }
    return M;
}

SimTake perform(const FaceRig& rig, const std::string& sentence, const std::vector<PhoneSegment>& phones,
                const std::vector<WordSegment>& words, const Audio& audio, const ActorStyle& style,
                const ActorOptions& options) {
    std::string why;
    if (!options.valid(&why)) throw UsageError(why);
    if (phones.empty()) throw Error("cannot perform '" + sentence + "': no phones");
    double duration = std::max(phones.back().end_s, audio.duration_s());
    const double rate = options.rate_hz;
    const std::int64_t frames = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(duration * rate - 1e-9)));
    const int n = rig.layout.size();

    SimTake take;
    take.sentence = sentence;
    take.style = style;
    take.weights = articulate(phones, words, rate, frames, style, options.articulation);
    const Eigen::MatrixXd W = take.weights * channel_to_shape_matrix(rig).transpose();  // #frames × #shapes

    std::mt19937_64 rng(style.seed ^ 0xC3D0C3D0ull);
    // Pivot of the head motion: in the neck, below and behind the face markers.
    Positions rest;
    marker_positions(rig, Eigen::VectorXd::Zero(rig.shape_count()), rest);
    Eigen::Vector3d centroid = rest.colwise().mean().transpose();
    const double face_height = rest.col(1).maxCoeff() - rest.col(1).minCoeff();
    Eigen::Vector3d pivot(centroid.x(), rest.col(1).minCoeff() - 0.25 * face_height, centroid.z() - 0.5 * face_height);
    HeadPath head(rng, options.head, pivot);

    auto init_take = [&](Take& t) {
        t.layout = rig.layout;
        t.rate_hz = rate;
        t.first_frame = 1;
        t.units = "mm";
        t.audio = audio;
        t.phones = phones;
        t.words = words;
        t.metadata["subject"] = "mofrag synthetic actor";
        t.metadata["rig"] = rig.name;
        t.metadata["sentence"] = sentence;
        t.frames.assign(static_cast<size_t>(frames), MarkerFrame(n));
    };
    init_take(take.truth);
    init_take(take.capture);
    take.truth.metadata["space"] = "head";
    take.capture.metadata["space"] = "capture";
    take.head_pose.resize(static_cast<size_t>(frames));

    Positions P(n, 3);
    Eigen::VectorXd w(rig.shape_count());
    for (std::int64_t f = 0; f < frames; ++f) {
        const double t = static_cast<double>(f) / rate;
        w = W.row(f).transpose();
        marker_positions(rig, w, P);
        MarkerFrame& tf = take.truth.frames[static_cast<size_t>(f)];
        MarkerFrame& cf = take.capture.frames[static_cast<size_t>(f)];
        const Eigen::Isometry3d T = head.pose(t);
        take.head_pose[static_cast<size_t>(f)] = T.matrix();
        tf.index = cf.index = f + 1;
        tf.source_time_s = tf.receive_time_s = cf.source_time_s = cf.receive_time_s = t;
        for (int i = 0; i < n; ++i) {
            tf.set(i, P.row(i).transpose());
            tf.residual(i) = 0;
            cf.set(i, T * Eigen::Vector3d(P.row(i).transpose()));
            cf.residual(i) = static_cast<float>(options.capture.noise_mm);
        }
    }

    // Capture imperfections, in a fixed order so a seed always gives the same take.
    const CaptureOptions& co = options.capture;
    std::normal_distribution<double> normal(0.0, 1.0);
    for (auto& cf : take.capture.frames)
        for (int i = 0; i < n; ++i)
            for (int a = 0; a < 3; ++a) cf.P(i, a) += co.noise_mm * normal(rng);

    // Occlusion gaps on lips and cheeks, more often while the head is turned away.
    const double rot_amp = std::max(1e-9, options.head.rotation_deg * kPi / 180);
    for (int i = 0; i < n; ++i) {
        const MarkerGroup g = rig.layout[i].group;
        if (g != MarkerGroup::LipUpper && g != MarkerGroup::LipLower && g != MarkerGroup::Cheek) continue;
        for (std::int64_t f = 0; f < frames; ++f) {
            const double t = static_cast<double>(f) / rate;
            const double p = co.gap_rate_hz / rate * (1 + co.turn_gap_gain * std::abs(head.yaw(t)) / rot_amp);
            if (uniform(rng, 0, 1) >= p) continue;
            const int len = co.gap_min_frames +
                            static_cast<int>(rng() % static_cast<std::uint64_t>(co.gap_max_frames - co.gap_min_frames + 1));
            const std::int64_t end = std::min<std::int64_t>(frames, f + len);
            for (std::int64_t k = f; k < end; ++k) {
                MarkerFrame& cf = take.capture.frames[static_cast<size_t>(k)];
                cf.state[static_cast<size_t>(i)] = SampleState::Occluded;
                cf.P.row(i).setZero();
                cf.residual(i) = -1;
            }
            take.imperfections.push_back({Imperfection::Kind::Gap, i, -1, f, static_cast<int>(end - f)});
            f = end;  // at least one visible frame between gaps
        }
    }

    // Nearest neighbour of each face marker at rest (for swaps).
    std::vector<int> neighbour(static_cast<size_t>(n), -1);
    for (int i = 0; i < n; ++i) {
        double best = 1e300;
        for (int j = 0; j < n; ++j) {
            if (j == i || (rig.layout[i].group == MarkerGroup::Jig) != (rig.layout[j].group == MarkerGroup::Jig)) continue;
            double d = (rest.row(i) - rest.row(j)).squaredNorm();
            if (d < best) best = d, neighbour[static_cast<size_t>(i)] = j;
        }
    }
    for (std::int64_t f = 0; f < frames; ++f) {
        MarkerFrame& cf = take.capture.frames[static_cast<size_t>(f)];
        for (int i = 0; i < n; ++i) {
            if (!cf.valid(i)) continue;
            if (co.spike_rate > 0 && uniform(rng, 0, 1) < co.spike_rate) {
                Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
                dir.normalize();
                cf.P.row(i) += (co.spike_mm * uniform(rng, 0.5, 1.0) * dir).transpose();
                take.imperfections.push_back({Imperfection::Kind::Spike, i, -1, f, 1});
            }
            const int j = neighbour[static_cast<size_t>(i)];
            if (co.swap_rate > 0 && j >= 0 && uniform(rng, 0, 1) < co.swap_rate && cf.valid(j)) {
                Eigen::RowVector3d tmp = cf.P.row(i);
                cf.P.row(i) = cf.P.row(j);
                cf.P.row(j) = tmp;
                take.imperfections.push_back({Imperfection::Kind::Swap, i, j, f, 1});
            }
        }
    }
    return take;
}

}  // namespace mofrag::sim
