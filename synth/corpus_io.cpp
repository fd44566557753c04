#include "synth/corpus_io.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/error.h"
#include "replay/json_file.h"
#include "core/rigid_alignment.h"
#include "replay/c3d.h"
#include "replay/layout_json.h"
#include "replay/take_io.h"
#include "replay/textgrid.h"
#include "replay/wav.h"

namespace mofrag::synth {

namespace fs = std::filesystem;

CorpusFolder read_corpus_folder(const fs::path& dir) {
    if (!fs::is_directory(dir)) throw IoError(dir, "not a corpus folder");
    CorpusFolder c;
    c.dir = dir;
    if (fs::exists(dir / "layout.json")) c.layout = replay::read_layout_json(dir / "layout.json");
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir)) {
        const auto ext = e.path().extension().string();
        if (e.is_regular_file() && (ext == ".c3d" || ext == ".trc")) files.push_back(e.path());
    }
    // By take name, the order UnitDatabase::append keeps.
    std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
        return a.stem().string() != b.stem().string() ? a.stem().string() < b.stem().string() : a < b;
    });
    if (files.empty()) throw Error(dir.string() + ": the corpus is empty (no NAME.c3d takes)");
    for (const auto& f : files) {
        c.names.push_back(f.stem().string());
        c.takes.push_back(replay::read_take(f));
        const fs::path truth = dir / "truth" / f.filename();
        if (fs::exists(truth)) c.truth.push_back(replay::read_take(truth));
        else c.truth.push_back(std::nullopt);
    }
    return c;
}

CorpusTake corpus_take(const std::string& name, const Take& motion, const std::vector<PhoneSegment>& phones,
                       const std::vector<WordSegment>& words, const MarkerLayout& layout) {
    CorpusTake t;
    t.name = name;
    t.phones = phones;
    t.words = words;
    for (const auto& w : words) t.text += (t.text.empty() ? "" : " ") + w.label;
    const auto map = name_mapping(motion.layout, layout);
    const int F = static_cast<int>(motion.frame_count());
    t.X.resize(F, 3 * layout.size());
    for (int i = 0; i < layout.size(); ++i) {
        const int j = map[static_cast<size_t>(i)];
        if (j < 0) throw Error("take " + name + ": has no marker '" + layout[i].name + "'");
        std::vector<int> valid;
        for (int n = 0; n < F; ++n)
            if (motion.frames[static_cast<size_t>(n)].valid(j)) valid.push_back(n);
        if (valid.empty()) throw Error("take " + name + ": marker '" + layout[i].name + "' is never visible");
        size_t v = 0;
        for (int n = 0; n < F; ++n) {
            while (v + 1 < valid.size() && valid[v + 1] <= n) ++v;
            const int a = valid[v];
            Eigen::RowVector3d p;
            if (n <= valid.front()) p = motion.frames[static_cast<size_t>(valid.front())].P.row(j);
            else if (a == n || v + 1 >= valid.size()) p = motion.frames[static_cast<size_t>(a)].P.row(j);
            else {
                const int b = valid[v + 1];
                const double u = static_cast<double>(n - a) / (b - a);
                p = (1 - u) * motion.frames[static_cast<size_t>(a)].P.row(j) + u * motion.frames[static_cast<size_t>(b)].P.row(j);
            }
            t.X.block<1, 3>(n, 3 * i) = p;
        }
    }
    return t;
}

std::map<std::string, Eigen::Vector3d> declared_jig_positions(const fs::path& dir) {
    std::map<std::string, Eigen::Vector3d> out;
    const fs::path path = dir / "manifest.json";
    if (!fs::exists(path)) return out;
    const nlohmann::json j = replay::read_json_file(path);
    if (!j.contains("layout") || !j["layout"].is_object() || !j["layout"].contains("markers") ||
        !j["layout"]["markers"].is_array())
        return out;
    for (const auto& m : j["layout"]["markers"]) {
        if (!m.is_object() || !m.contains("name") || !m["name"].is_string() || !m.contains("rest_mm")) continue;
        const auto& r = m["rest_mm"];
        if (!r.is_array() || r.size() != 3 || !r[0].is_number() || !r[1].is_number() || !r[2].is_number())
            throw FormatError(path, "marker " + m["name"].get<std::string>() + ": rest_mm must be [x, y, z]");
        out[m["name"].get<std::string>()] = Eigen::Vector3d(r[0].get<double>(), r[1].get<double>(), r[2].get<double>());
    }
    return out;
}

std::map<std::string, Eigen::Vector3d> mean_positions(const Take& take, const std::vector<std::string>& names) {
    std::map<std::string, Eigen::Vector3d> out;
    for (const auto& name : names) {
        const auto index = take.layout.index_of(name);
        if (!index) continue;
        const int i = *index;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        std::int64_t n = 0;
        for (const auto& f : take.frames)
            if (f.valid(i)) sum += f.P.row(i).transpose(), ++n;
        if (n > 0) out[name] = sum / static_cast<double>(n);
    }
    return out;
}

std::optional<double> align_to_reference(Take& take, const std::map<std::string, Eigen::Vector3d>& reference) {
    std::vector<std::string> names;
    for (const auto& [name, p] : reference) names.push_back(name);
    const auto have = mean_positions(take, names);
    if (have.size() < 3) return std::nullopt;
    Eigen::Matrix3Xd from(3, static_cast<Eigen::Index>(have.size())), to(3, static_cast<Eigen::Index>(have.size()));
    Eigen::Index c = 0;
    for (const auto& [name, p] : have) {
        from.col(c) = p;
        to.col(c) = reference.at(name);
        ++c;
    }
    // Collinear (or coincident) points leave the rotation about their line undetermined.
    const std::optional<Eigen::Isometry3d> T = rigid_alignment(from, to, nullptr);
    if (!T) return std::nullopt;
    const Eigen::Matrix3d R = T->linear();
    const Eigen::RowVector3d t = T->translation().transpose();
    for (auto& f : take.frames) f.P = ((f.P * R.transpose()).rowwise() + t).eval();
    const Eigen::Matrix3Xd moved = (R * from).colwise() + T->translation();
    return std::sqrt((moved - to).squaredNorm() / static_cast<double>(have.size()));
}

fs::path database_path(const fs::path& corpus_dir) { return corpus_dir / "units.mfdb"; }

Eigen::MatrixXd take_matrix(const Take& take) {
    Eigen::MatrixXd X(take.frame_count(), 3 * take.marker_count());
    for (int n = 0; n < take.frame_count(); ++n)
        for (int i = 0; i < take.marker_count(); ++i) X.block<1, 3>(n, 3 * i) = take.frames[static_cast<size_t>(n)].P.row(i);
    return X;
}

std::string units_json(const SynthResult& r, int indent) {
    nlohmann::json j;
    j["text"] = r.take.metadata.count("text") ? r.take.metadata.at("text") : std::string();
    j["duration_s"] = r.take.duration_s();
    j["rate_hz"] = r.take.rate_hz;
    j["frames"] = r.take.frame_count();
    auto units = nlohmann::json::array();
    for (const auto& u : r.units)
        units.push_back({{"take", u.take}, {"kind", u.kind}, {"phones", u.phones},
                         {"source_first_phone", u.source_first_phone}, {"target_first_phone", u.target_first_phone},
                         {"source_start_s", u.source_start_s}, {"source_end_s", u.source_end_s},
                         {"target_start_s", u.target_start_s}, {"target_end_s", u.target_end_s},
                         {"target_cost", u.target_cost}, {"join_cost", u.join_cost}});
    j["units"] = units;
    auto joins = nlohmann::json::array();
    for (size_t k = 0; k < r.join_times_s.size(); ++k) joins.push_back({{"time_s", r.join_times_s[k]}, {"width_s", r.join_widths_s[k]}});
    j["joins"] = joins;
    return j.dump(indent);
}

SynthFiles write_synth_outputs(const fs::path& out_dir, const std::string& stem, const SynthResult& r) {
    std::error_code ec;
    fs::create_directories(out_dir, ec);
    if (!fs::is_directory(out_dir)) throw IoError(out_dir, "cannot create the output folder");
    SynthFiles f;
    f.c3d = out_dir / (stem + ".c3d");
    f.textgrid = out_dir / (stem + ".TextGrid");
    f.units_json = out_dir / (stem + ".units.json");
    Take motion = r.take;
    motion.audio.reset();  // the audio goes in its own WAV
    replay::write_c3d(f.c3d, motion);
    if (r.take.audio) {
        f.wav = out_dir / (stem + ".wav");
        replay::write_wav(f.wav, *r.take.audio);
    }
    const double xmax = std::max(r.take.duration_s(), r.take.phones.empty() ? 0.0 : r.take.phones.back().end_s);
    auto grid = replay::textgrid_from_segments(r.take.phones, r.take.words, xmax);
    replay::TextGridTier units{"units", {}};
    double t = 0;
    for (const auto& u : r.units) {
        const double a = std::max(t, u.target_start_s), b = std::min(xmax, u.target_end_s);
        if (b <= a) continue;
        if (a > t) units.intervals.push_back({"", t, a});
        std::ostringstream label;
        label << u.take << ":" << u.source_first_phone << "+" << u.phones.size() << " " << u.kind;
        units.intervals.push_back({label.str(), a, b});
        t = b;
    }
    if (t < xmax) units.intervals.push_back({"", t, xmax});
    grid.tiers.push_back(units);
    replay::write_textgrid(f.textgrid, grid);
    std::ofstream out(f.units_json);
    out << units_json(r) << '\n';
    if (!out) throw IoError(f.units_json, "write failed");
    return f;
}

}  // namespace mofrag::synth
