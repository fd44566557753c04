#pragma once
#include <cstdint>
#include <span>
#include <vector>

namespace mofrag::synth {

/// Suffix array with LCP over a sequence of non-negative integer symbols (phone ids and
/// per-sentence separators). Answers "which suffixes start with this pattern" and "longest
/// prefix of a pattern that occurs" by narrowing a row interval one symbol at a time with
/// binary search: O(m log n) for a pattern of m symbols, independent of the corpus size
/// otherwise.
class SuffixArray {
public:
    /// A half-open interval [lo, hi) of suffix-array rows whose suffixes share a prefix.
    struct Range {
        int lo = 0, hi = 0;
        int size() const { return hi - lo; }
        bool empty() const { return hi <= lo; }
    };

    SuffixArray() = default;
    /// Builds the index of `text` (prefix doubling with radix-sorted rank pairs, O(n log n);
    /// LCP by Kasai's algorithm). Symbols must be ≥ 0.
    explicit SuffixArray(std::vector<std::int32_t> text);
    /// Restores an index from stored arrays (no checking beyond sizes; see valid()).
    SuffixArray(std::vector<std::int32_t> text, std::vector<std::int32_t> sa, std::vector<std::int32_t> lcp);

    int size() const { return static_cast<int>(text_.size()); }
    const std::vector<std::int32_t>& text() const { return text_; }
    /// sa()[r] = start position of the r-th smallest suffix.
    const std::vector<std::int32_t>& sa() const { return sa_; }
    /// lcp()[r] = length of the common prefix of suffixes sa()[r-1] and sa()[r]; lcp()[0] = 0.
    const std::vector<std::int32_t>& lcp() const { return lcp_; }

    /// Rows whose suffix starts with `pattern` (empty range if none).
    Range find(std::span<const std::int32_t> pattern) const;
    /// Rows of range `r` (all sharing a prefix of length `depth`) whose next symbol is `c`.
    Range refine(Range r, int depth, std::int32_t c) const;
    /// Ranges of every prefix of `pattern` that occurs: out[k] is the range for the first
    /// k+1 symbols; out.size() is the length of the longest occurring prefix.
    std::vector<Range> prefix_ranges(std::span<const std::int32_t> pattern) const;
    /// True if sa is a permutation sorted by suffix and lcp matches (O(n log n) check).
    bool valid() const;

private:
    std::vector<std::int32_t> text_, sa_, lcp_;
    std::int32_t symbol_at(std::int32_t pos) const { return pos < size() ? text_[static_cast<size_t>(pos)] : -1; }
};

}  // namespace mofrag::synth
