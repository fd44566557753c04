#include "synth/output_files.h"

#include <unistd.h>

#include <system_error>
#include <vector>

#include "core/error.h"

namespace mofrag::synth {

namespace fs = std::filesystem;

SynthFiles write_synth_outputs_atomically(const fs::path& out_dir, const std::string& stem, const SynthResult& result,
                                          const std::function<void(const fs::path& dir)>& more) {
    std::error_code ec;
    const bool existed = fs::exists(out_dir, ec);
    const fs::path tmp = out_dir / ("." + stem + ".partial-" + std::to_string(::getpid()));
    auto clean_up = [&] {
        std::error_code ignore;
        fs::remove_all(tmp, ignore);
        if (!existed) fs::remove(out_dir, ignore);  // only removes it when empty
    };
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp, ec);
    if (!fs::is_directory(tmp)) {
        clean_up();
        throw IoError(out_dir, "cannot create the output folder" + (ec ? " (" + ec.message() + ")" : std::string()));
    }
    SynthFiles files;
    try {
        files = write_synth_outputs(tmp, stem, result);
        if (more) more(tmp);
        // Everything is written: move it into place. A rename within one folder's file system
        // replaces the old file in one step.
        std::vector<fs::path> written;
        for (const auto& e : fs::directory_iterator(tmp)) written.push_back(e.path());
        for (const auto& p : written)  // what would stop a rename, before anything moves
            if (fs::is_directory(out_dir / p.filename()))
                throw IoError(out_dir / p.filename(), "is a folder, cannot be replaced by the output file");
        for (const auto& p : written) {
            fs::rename(p, out_dir / p.filename(), ec);
            if (ec) throw IoError(out_dir / p.filename(), "cannot move the new file into place (" + ec.message() + ")");
        }
    } catch (...) {
        clean_up();
        throw;
    }
    fs::remove(tmp, ec);
    auto moved = [&](const fs::path& p) { return p.empty() ? p : out_dir / p.filename(); };
    files.c3d = moved(files.c3d);
    files.wav = moved(files.wav);
    files.textgrid = moved(files.textgrid);
    files.units_json = moved(files.units_json);
    return files;
}

}  // namespace mofrag::synth
