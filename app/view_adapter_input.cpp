#include <algorithm>

#include "app/view_adapter.h"
#include "core/error.h"
#include "replay/layout_json.h"
#include "replay/obj.h"
#include "replay/pc2.h"
#include "replay/take_io.h"
#include "replay/wav.h"

namespace mofrag::app {

namespace fs = std::filesystem;

namespace {
std::string lower_ext(const fs::path& p) {
    std::string e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return e;
}
}  // namespace

ViewInput load_view_input(const fs::path& input) {
    ViewInput in;
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
        // A synthesis output folder: one take file, optionally a WAV. Prefer names that say
        // what they are (synth.c3d / *.c3d over truth/ copies).
        std::vector<fs::path> takes, wavs;
        for (const auto& e : fs::directory_iterator(input)) {
            if (!e.is_regular_file()) continue;
            std::string x = lower_ext(e.path());
            if (x == ".c3d" || x == ".trc") takes.push_back(e.path());
            if (x == ".wav") wavs.push_back(e.path());
        }
        std::sort(takes.begin(), takes.end());
        std::sort(wavs.begin(), wavs.end());
        if (takes.empty()) throw UsageError(input.string() + ": no .c3d or .trc take in this folder");
        fs::path take = takes.front();
        in.take = replay::read_take(take);
        in.source = take.string();
        fs::path same = take;
        same.replace_extension(".wav");
        if (fs::exists(same))
            in.audio = same;
        else if (!wavs.empty())
            in.audio = wavs.front();
        return in;
    }
    if (!fs::exists(input, ec)) throw IoError(input, "no such file or folder");
    std::string x = lower_ext(input);
    if (x != ".c3d" && x != ".trc")
        throw UsageError(input.string() + ": expected a .c3d or .trc take or a synthesis output folder");
    in.take = replay::read_take(input);
    in.source = input.string();
    fs::path wav = input;
    wav.replace_extension(".wav");
    if (fs::exists(wav)) in.audio = wav;
    return in;
}

ViewInput load_point_cache(const fs::path& pc2, const fs::path& mesh_obj, double rate_hz) {
    if (!(rate_hz > 0 && rate_hz <= 10000)) throw UsageError("point cache rate must be in (0, 10000] Hz");
    std::error_code ec;
    if (!fs::exists(pc2, ec)) throw IoError(pc2, "no such file");
    auto mesh = std::make_shared<Mesh>(replay::read_obj(mesh_obj));
    replay::Pc2Header h;
    std::vector<Eigen::MatrixX3d> frames = replay::read_pc2(pc2, &h);
    if (h.points != mesh->vertex_count())
        throw UsageError(pc2.string() + " has " + std::to_string(h.points) + " points per frame but " +
                         mesh_obj.string() + " has " + std::to_string(mesh->vertex_count()) + " vertices");
    if (frames.empty()) throw UsageError(pc2.string() + ": the point cache has no frames");
    ViewInput in;
    in.source = pc2.string();
    PointCache c;
    c.mesh = mesh;
    c.rate_hz = rate_hz;
    c.frames.reserve(frames.size());
    for (auto& f : frames) {
        c.frames.push_back(std::make_shared<const Eigen::MatrixX3f>(f.cast<float>()));
        f.resize(0, 3);  // release the double copy as we go
    }
    in.cache = std::move(c);
    fs::path wav = pc2;
    wav.replace_extension(".wav");
    if (fs::exists(wav, ec)) in.audio = wav;
    return in;
}

std::unique_ptr<FaceDriver> face_for(const MarkerLayout& take_layout, const std::string& rig,
                                     const std::optional<fs::path>& mesh, const std::optional<fs::path>& layout,
                                     deform::Method method, std::string* note) {
    try {
        sim::FaceRig r;
        if (mesh) {
            if (!layout) throw UsageError("--mesh needs --layout (a layout JSON binding markers to vertices)");
            r.name = mesh->filename().string();
            r.neutral = replay::read_obj(*mesh);
            r.layout = replay::read_layout_json(*layout);
            r.jig_rest.resize(0, 3);
        } else if (rig == "none") {
            if (note) *note = "no face (--rig none)";
            return nullptr;
        } else {
            r = sim::rig_from_spec(rig, layout);
        }
        return FaceDriver::make(r, take_layout, method, note);
    } catch (const UsageError&) {
        throw;
    } catch (const std::exception& e) {
        if (note) *note = e.what();
        return nullptr;
    }
}

}  // namespace mofrag::app
