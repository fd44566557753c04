#pragma once
// Outputs of one synthesised utterance written all or nothing.
#include <filesystem>
#include <functional>
#include <string>

#include "synth/corpus_io.h"

namespace mofrag::synth {

/// write_synth_outputs() so that OUT_DIR gets every file of the output or none: the files
/// are written into a fresh hidden folder inside `out_dir` (OUT_DIR/.STEM.partial-PID), then
/// renamed into place, replacing files of the same names. `more` (optional) writes further
/// files of the same output (e.g. STEM.pc2) into the folder it is given. When anything
/// throws, the hidden folder and all it holds are removed (and `out_dir` too if this call
/// created it and it is empty), and the exception goes on. Returns the final paths.
SynthFiles write_synth_outputs_atomically(const std::filesystem::path& out_dir, const std::string& stem,
                                          const SynthResult& result,
                                          const std::function<void(const std::filesystem::path& dir)>& more = {});

}  // namespace mofrag::synth
