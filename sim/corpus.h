#pragma once
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/actor.h"

namespace mofrag::sim {

/// Options of `mofrag simulate`.
struct CorpusOptions {
    std::filesystem::path out;                    ///< output folder (created)
    /// Grammar sentences to record (sim::choose_sentences): at least cover_size(seed).words;
    /// from cover_size(seed).diphones on (35 for seed 1, at most 38 for seeds 1..1000) they
    /// contain every diphone of the grammar, so every grammar sentence can be synthesised.
    int sentences = 55;
    std::uint64_t seed = 1;
    std::string rig = "procedural";               ///< "procedural" or a rig folder
    std::optional<std::filesystem::path> layout;  ///< layout JSON for a rig folder
    std::optional<std::filesystem::path> text;    ///< prompts, one a line (replaces the set)
    /// Built-in sentence set when there is no `text`: "time" (the time-domain grammar, chosen
    /// for coverage by choose_sentences) or "general" (the first `sentences` of the 720 IEEE
    /// Harvard sentences, harvard_sentences()).
    std::string set = "time";
    ActorOptions actor;
    int threads = 0;                              ///< motion threads; 0 = hardware
    bool valid(std::string* why) const;
};

/// What was written.
struct CorpusSummary {
    std::filesystem::path out;
    std::string rig;
    int takes = 0;
    std::int64_t frames = 0;
    double seconds = 0;                      ///< total audio, s
    int markers = 0;
    std::vector<std::string> names;          ///< take names in order
    std::vector<std::string> unused_channels;  ///< articulation channels the rig has no shape for
};

/// Writes the corpus: per take NAME.c3d, NAME.wav, NAME.TextGrid, truth/NAME.c3d,
/// truth/NAME.weights.json, truth/NAME.imperfections.json; then layout.json and
/// manifest.json. Deterministic for the options (byte-identical files). `progress(done,
/// total)` is called from the calling thread. Throws UsageError for bad options, Error if
/// Festival cannot speak a prompt (naming it), IoError for write failures.
CorpusSummary write_corpus(const CorpusOptions& options,
                           const std::function<void(int, int)>& progress = {});

}  // namespace mofrag::sim
