#pragma once
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/marker_layout.h"
#include "core/take.h"
#include "synth/suffix_array.h"

namespace mofrag::synth {

/// One labelled take of a corpus as the unit database keeps it.
struct CorpusTake {
    std::string name;                  ///< take name (file stem)
    std::string text;                  ///< sentence (words joined by spaces), may be empty
    Eigen::MatrixXd X;                 ///< #frames × 3·#markers, mm, head space; row n at n / rate s
    std::vector<PhoneSegment> phones;  ///< contiguous (tile_phones), normalised, s from frame 0
    std::vector<WordSegment> words;    ///< s from frame 0
    double duration_s(double rate_hz) const { return static_cast<double>(X.rows()) / rate_hz; }
};

/// Where a phone sequence occurs: take index and its first phone within that take.
struct Occurrence {
    int take = 0;
    int first_phone = 0;
    bool operator==(const Occurrence&) const = default;
};

/// Diphone coverage of a corpus against a phone set.
struct Coverage {
    int takes = 0, phones = 0, words = 0, syllables = 0, diphones = 0;  ///< fragment counts
    int distinct_diphones = 0;             ///< distinct adjacent phone pairs present
    int possible_diphones = 0;             ///< |phone set|² (pau–pau excluded)
    std::vector<std::string> phone_set;    ///< the set measured against
    std::vector<std::string> missing_phones;             ///< phones of the set never seen
    std::vector<std::pair<std::string, std::string>> present;  ///< distinct diphones, sorted
    int longest_repeat = 0;  ///< longest phone sequence occurring twice (from the LCP array)
};

/// How the motion of a database's takes was made, so that takes added later are made alike.
struct BuildInfo {
    /// "truth", "clean" or "raw" (as `corpus build --source` resolved it); empty for a database
    /// saved before this was recorded.
    std::string source;
    /// Jig markers' positions (mm, head space) that "clean" takes were moved onto (see
    /// align_to_reference); empty for other sources.
    std::map<std::string, Eigen::Vector3d> head_frame;
};

/// One `corpus add`: which takes came in and the diphone coverage they brought.
struct CorpusAddition {
    std::string time_utc;                   ///< when, ISO 8601 ("2026-12-18T19:02:11Z")
    std::vector<std::string> takes;         ///< names in the database
    int diphones_before = 0, diphones_after = 0;  ///< distinct diphones
    int words_before = 0, words_after = 0;        ///< distinct words (lower case)
    std::vector<std::string> new_diphones;  ///< "a-b", sorted
};

/// The corpus and its index of every fragment by phone sequence. Every contiguous run of
/// phones of every take — sentence, word, syllable, diphone — is found through a suffix array
/// over the concatenated phone sequence (one separator per take, so no match crosses takes).
class UnitDatabase {
public:
    UnitDatabase() = default;
    /// Builds the index. Every take must have X.cols() == 3·layout.size(), ≥ 1 phone and
    /// phones that end within one frame of its length; throws mofrag::Error naming the take
    /// otherwise, and for an empty corpus. Phones are tiled (tile_phones) first.
    static UnitDatabase build(MarkerLayout layout, double rate_hz, std::vector<CorpusTake> takes);

    /// Adds takes without touching the motion of the ones it holds: the new takes are checked
    /// as build() checks them, placed among the others in name order (the order build() gets
    /// them from read_corpus_folder, so the result equals a build over all takes unit for
    /// unit) and the phone index is rebuilt from the stored labels. Throws mofrag::Error (the
    /// database unchanged) for a bad take or a name the database already has.
    void append(std::vector<CorpusTake> takes);

    const BuildInfo& build_info() const { return build_info_; }
    void set_build_info(BuildInfo info) { build_info_ = std::move(info); }
    /// Every `corpus add` so far, oldest first.
    const std::vector<CorpusAddition>& additions() const { return additions_; }
    void add_addition(CorpusAddition a) { additions_.push_back(std::move(a)); }

    /// Writes the database (motion, labels and index) to `path` (format in unit_database.cpp
    /// and docs: "MFDB" binary). Throws IoError.
    void save(const std::filesystem::path& path) const;
    /// Reads a file written by save(); throws FormatError / IoError.
    static UnitDatabase load(const std::filesystem::path& path);

    const MarkerLayout& layout() const { return layout_; }
    double rate_hz() const { return rate_hz_; }
    const std::vector<CorpusTake>& takes() const { return takes_; }
    int take_count() const { return static_cast<int>(takes_.size()); }
    /// Index of the take with this name, or -1.
    int take_index(const std::string& name) const;

    /// Phone id of a normalised phone name, or -1 if it never occurs in the corpus.
    int phone_id(const std::string& phone) const;
    const std::string& phone_name(int id) const { return phones_[static_cast<size_t>(id)]; }
    int phone_count() const { return static_cast<int>(phones_.size()); }
    /// Phone ids of take `take` (one per phone segment).
    std::span<const std::int32_t> take_phone_ids(int take) const;

    /// Longest prefix of `target` (phone ids; -1 = unknown) that occurs in the corpus, as
    /// the suffix-array ranges of each of its prefixes (see SuffixArray::prefix_ranges).
    std::vector<SuffixArray::Range> prefix_ranges(std::span<const std::int32_t> target) const;
    /// Occurrences in a range, in suffix-array order; at most `limit` (< 0: all).
    std::vector<Occurrence> occurrences(SuffixArray::Range range, int limit = -1) const;
    /// Every occurrence of exactly this phone sequence.
    std::vector<Occurrence> find(std::span<const std::int32_t> phones) const;
    const SuffixArray& index() const { return index_; }

    /// Coverage against `phone_set` (normalised names); empty = the corpus's own phones.
    Coverage coverage(const std::vector<std::string>& phone_set = {}) const;

    /// RMS deviation of marker coordinates from each take's mean pose, mm (scale for costs).
    double position_scale() const { return position_scale_; }
    /// RMS marker-coordinate velocity over the corpus, mm/s (scale for costs).
    double velocity_scale() const { return velocity_scale_; }
    /// Columns of X used for join costs: the coordinates of markers that move (lips, jaw,
    /// chin, cheeks; all markers when the layout has no groups).
    const std::vector<int>& join_columns() const { return join_columns_; }

private:
    MarkerLayout layout_;
    double rate_hz_ = 0;
    std::vector<CorpusTake> takes_;
    std::vector<std::string> phones_;
    std::unordered_map<std::string, int> phone_ids_;
    SuffixArray index_;
    std::vector<std::int32_t> pos_take_, pos_phone_;  ///< per text position (separators: -1)
    std::vector<std::int32_t> take_offset_;           ///< first text position of each take
    double position_scale_ = 1, velocity_scale_ = 1;
    std::vector<int> join_columns_;
    BuildInfo build_info_;
    std::vector<CorpusAddition> additions_;
    void index_phones();
    void finish_build();
};

}  // namespace mofrag::synth
