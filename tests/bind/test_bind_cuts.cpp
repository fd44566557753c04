#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "bind/bind.h"
#include "core/error.h"
#include "replay/obj.h"
#include "replay/take_io.h"
#include "tests/support/test_support.h"

namespace mofrag {
namespace {

namespace fs = std::filesystem;

std::set<std::string> band_of(const bind::Binding& b) {
    std::set<std::string> s;
    for (const auto& j : b.jig) s.insert(j.name);
    return s;
}

std::string joined(const std::set<std::string>& s) {
    std::string out;
    for (const auto& n : s) out += (out.empty() ? "" : " ") + n;
    return out;
}

// Cuts of 3 to 9 s at different places of the real facial take (OptiTrack, 100 Hz), each
// written as a C3D file and read back as a studio would hand it over, bound to the ICT
// FaceKit with no hand work: every cut finds the whole take's head band (root-1..4, the
// markers off the skin), never face markers that held still in it. In a cut with expression
// the band is clearly the most rigid set (confidence >= the margin); in one where the face
// barely moved it is not (face markers are as rigid): bind then tells the band by the fit
// (clearly off the skin) or refuses in one line naming --jig, and binds the band named. The
// table prints the band, its confidence, the scale and the rotation from the whole take's.
TEST(BindRealTake, CutsFindTheWholeTakesBand) {
    MOFRAG_SHARED_DATA_OR_SKIP(ict, "meshes/ict-facekit/generic_neutral_mesh.obj");
    MOFRAG_SHARED_DATA_OR_SKIP(c3d, "c3d/sample_29__Facial-Sing.c3d");
    const Mesh mesh = replay::read_obj(ict);
    replay::C3dReadOptions ro;
    ro.warn = [](const std::string&) {};
    const Take take = replay::read_take(c3d, ro);
    ASSERT_EQ(take.rate_hz, 100);
    const fs::path dir = test::temp_dir("bind_cuts");
    struct Cut {
        double start_s, length_s;
        bool weak;  // the face hardly moves: no evidence for the band
    };
    const std::vector<Cut> cuts = {{0, 6, true},  {3, 5, false},  {8, 9, false},     {12.5, 3, false},
                                   {15, 7, false}, {20, 9, false}, {26.5, 3.5, true}};
    const bind::BindResult whole = bind::bind_take(mesh, ict, take, c3d.string(), {});
    const std::set<std::string> band = band_of(whole.binding);
    EXPECT_EQ(band, (std::set<std::string>{"root-1", "root-2", "root-3", "root-4"})) << whole.jig_note;
    EXPECT_GE(whole.band_confidence, 1.5);
    const Eigen::Matrix3d R = whole.binding.take_to_mesh.R;
    auto row = [](const char* what, const bind::BindResult& r, const Eigen::Matrix3d& R0, const char* how) {
        const double deg = Eigen::AngleAxisd(r.binding.take_to_mesh.R * R0.transpose()).angle() * 180 / M_PI;
        std::printf("[bind] %-10s %-28s %5.2f %7.4f %7.2f %s\n", what, joined(band_of(r.binding)).c_str(),
                    r.band_confidence, r.binding.take_to_mesh.scale, deg, how);
    };
    std::printf("[bind] %-10s %-28s %5s %7s %7s\n", "cut (s)", "band", "conf", "scale", "rot deg");
    row("0-30", whole, R, "");
    for (const Cut& c : cuts) {
        Take cut = take;
        const auto k0 = static_cast<std::ptrdiff_t>(std::lround(c.start_s * take.rate_hz));
        const auto n = static_cast<std::ptrdiff_t>(std::lround(c.length_s * take.rate_hz));
        ASSERT_LE(k0 + n, static_cast<std::ptrdiff_t>(take.frames.size()));
        cut.frames.assign(take.frames.begin() + k0, take.frames.begin() + k0 + n);
        cut.first_frame = take.first_frame + k0;
        cut.events.clear();
        cut.audio.reset();
        cut.analog.reset();
        char name[64], what[32];
        std::snprintf(name, sizeof name, "cut_%.1f_%.1f.c3d", c.start_s, c.length_s);
        std::snprintf(what, sizeof what, "%.1f-%.1f", c.start_s, c.start_s + c.length_s);
        replay::write_take(dir / name, cut);
        const Take back = replay::read_take(dir / name, ro);
        ASSERT_EQ(back.frame_count(), n);
        bind::BindOptions o;
        bind::BindResult r;
        const char* how = "";
        try {
            r = bind::bind_take(mesh, ict, back, name, o);
        } catch (const FormatError& e) {
            // Only where the evidence is weak, and with one line that says what to do.
            EXPECT_TRUE(c.weak) << what << ": " << e.what();
            EXPECT_NE(std::string(e.what()).find("no clear head band"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("--jig"), std::string::npos) << e.what();
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
            o.jig_names = std::vector<std::string>(band.begin(), band.end());
            r = bind::bind_take(mesh, ict, back, name, o);
            how = "(refused: no clear band; bound with --jig)";
        }
        if (!*how && c.weak) how = "(weak rigidity: told by the fit)";
        row(what, r, R, how);
        EXPECT_EQ(band_of(r.binding), band) << what << ": " << r.jig_note;
        if (!c.weak) {
            EXPECT_GE(r.band_confidence, o.band_margin) << what;
        }
    }
}

}  // namespace
}  // namespace mofrag
