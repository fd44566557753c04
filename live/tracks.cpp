#include "live/tracks.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <unistd.h>

#include "bind/binding_file.h"
#include "core/error.h"
#include "live/faces.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/wav.h"

namespace mofrag::live {

namespace fs = std::filesystem;

namespace {
// The take the track plays: frames required, a rate (60 Hz when it has none).
Take playable(Take take) {
    if (take.frames.empty()) throw UsageError("render: the input has no frames");
    if (!(take.rate_hz > 0)) take.rate_hz = 60;
    return take;
}
Pacing unpaced(const Clock* clock) {
    Pacing p;
    p.clock = clock;
    return p;
}
}  // namespace

TakeTrack::TakeTrack(Take take, const EngineOptions& options, std::shared_ptr<const deform::FaceBinding> face,
                     std::string* note)
    : source_(playable(std::move(take)), unpaced(&clock_)),
      rate_hz_(source_.take().rate_hz),
      duration_s_(source_.take().duration_s()) {
    EngineOptions o = options;
    o.face_every_frame = false;  // only the rendered instants are deformed
    const Take& t = source_.take();
    engine_ = make_engine(t.layout, t.rate_hz, o, std::move(face), &clock_, note);
    if (engine_->face()) check_take_on_face(engine_->face()->binding(), t);  // not a torn head
    view_ = std::make_unique<ViewSink>([this](std::shared_ptr<const ViewState> s) { last_ = std::move(s); }, -1.0);
    engine_->add_sink(view_.get());
    view_->begin(*engine_);
}

std::shared_ptr<const ViewState> TakeTrack::state_at(double t_s) {
    const std::int64_t n = source_.take().frame_count();
    const auto row = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(t_s * rate_hz_ + 1e-9)), 0, n - 1);
    // Every frame up to the one shown goes through the chain; the shown one is published.
    while (source_.position() <= row) {
        if (source_.position() == row) view_->force_next();
        engine_->process(*source_.next());
    }
    return last_;
}

PointCacheTrack::PointCacheTrack(const fs::path& pc2, const fs::path& mesh_obj, double rate_hz) : rate_hz_(rate_hz) {
    if (!(rate_hz > 0 && rate_hz <= 10000)) throw UsageError("point cache rate must be in (0, 10000] Hz");
    std::error_code ec;
    if (!fs::exists(pc2, ec)) throw IoError(pc2, "no such file");
    mesh_ = std::make_shared<const Mesh>(replay::read_obj(mesh_obj));
    replay::Pc2Header h;
    std::vector<Eigen::MatrixX3d> frames = replay::read_pc2(pc2, &h);
    if (h.points != mesh_->vertex_count())
        throw UsageError(pc2.string() + " has " + std::to_string(h.points) + " points per frame but " +
                         mesh_obj.string() + " has " + std::to_string(mesh_->vertex_count()) + " vertices");
    if (frames.empty()) throw UsageError(pc2.string() + ": the point cache has no frames");
    frames_.reserve(frames.size());
    for (auto& f : frames) {
        frames_.push_back(std::make_shared<const Eigen::MatrixX3f>(f.cast<float>()));
        f.resize(0, 3);  // release the double copy as we go
    }
}

std::shared_ptr<const ViewState> PointCacheTrack::state_at(double t_s) {
    auto row = static_cast<std::int64_t>(std::floor(t_s * rate_hz_ + 1e-9));
    row = std::clamp<std::int64_t>(row, 0, frame_count() - 1);
    auto s = std::make_shared<ViewState>();
    s->mesh = mesh_;
    s->V = frames_[static_cast<size_t>(row)];
    s->frame_index = row;
    s->position = row;
    s->time_s = static_cast<double>(row) / rate_hz_;
    s->rate_hz = rate_hz_;
    return s;
}

RenderInputs::~RenderInputs() {
    if (!temp_wav.empty()) {
        std::error_code ec;
        fs::remove(temp_wav, ec);
    }
}

namespace {

bool is_pc2(const fs::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e == ".pc2";
}

// A point cache has no clock of its own: the request's rate, else its frames spread over the
// audio (the request's, else the WAV beside it), else 60 Hz.
std::unique_ptr<PointCacheTrack> cache_track(const fs::path& pc2, const RenderRequest& r,
                                             std::optional<fs::path>* audio) {
    // A binding's point cache (from `deform --binding`) has the binding's mesh as topology.
    const std::optional<fs::path> mesh = r.mesh ? r.mesh : r.binding ? std::optional<fs::path>(bind::read_binding(*r.binding).mesh) : std::nullopt;
    if (!mesh) throw UsageError(pc2.string() + ": a point cache needs --mesh NEUTRAL.obj (its topology) or --binding");
    auto t = std::make_unique<PointCacheTrack>(pc2, *mesh, r.pc2_rate_hz > 0 ? r.pc2_rate_hz : 60);
    fs::path wav = pc2;
    wav.replace_extension(".wav");
    std::error_code ec;
    if (!*audio && fs::exists(wav, ec)) *audio = wav;
    if (!(r.pc2_rate_hz > 0) && *audio) {
        const double s = replay::read_wav(**audio).duration_s();
        if (s > 0) t->set_rate_hz(static_cast<double>(t->frame_count()) / s);
    }
    return t;
}

std::unique_ptr<StateTrack> take_track(const fs::path& input, const RenderRequest& r,
                                       std::shared_ptr<const deform::FaceBinding> face, std::optional<fs::path>* audio,
                                       std::optional<Audio>* embedded, double* rate, std::string* note) {
    TakeInput in = load_take_input(input);
    if (r.binding && face) require_face_markers(*face, in.take.layout, input.string(), r.binding->string());
    if (!r.frames.whole()) {
        // The sound follows the cut: the WAV that would play (the request's, else the input's)
        // is cut with the take and muxed as its embedded audio.
        const std::optional<fs::path> wav = *audio ? *audio : in.audio;
        if (embedded && wav) in.take.audio = replay::read_wav(*wav);
        *audio = std::nullopt;
        in.audio.reset();
        in.take = replay::cut_take(std::move(in.take), r.frames);
    }
    if (!*audio && in.audio) *audio = in.audio;
    if (embedded && in.take.audio && !in.take.audio->samples.empty()) *embedded = *in.take.audio;
    auto t = std::make_unique<TakeTrack>(std::move(in.take), r.engine, std::move(face), note);
    if (rate) *rate = t->rate_hz();
    return t;
}

}  // namespace

RenderInputs prepare_render(const RenderRequest& r) {
    if (r.pc2_rate_hz < 0 || !std::isfinite(r.pc2_rate_hz)) throw UsageError("--rate must be > 0 Hz");
    if (!r.frames.whole() && (is_pc2(r.input) || (r.side && is_pc2(*r.side))))
        throw UsageError("--frames needs takes: a point cache has no frame numbers");
    RenderInputs in;
    std::optional<fs::path> audio = r.audio;
    std::shared_ptr<const deform::FaceBinding> face;
    const bool main_pc2 = is_pc2(r.input), side_pc2 = r.side && is_pc2(*r.side);
    if (!main_pc2 || (r.side && !side_pc2)) face = load_face(r.rig, r.mesh, r.layout, r.binding);  // a take needs its face
    std::optional<Audio> embedded;
    if (main_pc2) {
        auto t = cache_track(r.input, r, &audio);
        in.input_rate_hz = t->rate_hz();
        in.main = std::move(t);
    } else {
        in.main = take_track(r.input, r, face, &audio, &embedded, &in.input_rate_hz, &in.note);
    }
    if (r.side) {
        std::optional<fs::path> none;
        if (side_pc2) in.side = cache_track(*r.side, r, &none);
        else in.side = take_track(*r.side, r, face, &none, nullptr, nullptr, nullptr);
    }
    if (!audio && embedded) {
        in.temp_wav = fs::temp_directory_path() / ("mofrag_render_" + std::to_string(::getpid()) + ".wav");
        replay::write_wav(in.temp_wav, *embedded);
        audio = in.temp_wav;
    }
    if (audio) {
        in.audio = audio;
        in.audio_s = replay::read_wav(*audio).duration_s();
    }
    return in;
}

}  // namespace mofrag::live
