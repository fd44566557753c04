#include "synth/suffix_array.h"

#include <algorithm>
#include <numeric>

#include "core/error.h"

namespace mofrag::synth {

namespace {

// One stable counting-sort pass of `idx` by key(idx) in [0, k).
template <typename Key>
void counting_sort(std::vector<std::int32_t>& idx, std::vector<std::int32_t>& tmp, int k, Key key) {
    std::vector<std::int32_t> count(static_cast<size_t>(k) + 1, 0);
    for (auto i : idx) ++count[static_cast<size_t>(key(i)) + 1];
    for (int c = 0; c < k; ++c) count[static_cast<size_t>(c) + 1] += count[static_cast<size_t>(c)];
    tmp.resize(idx.size());
    for (auto i : idx) tmp[static_cast<size_t>(count[static_cast<size_t>(key(i))]++)] = i;
    idx.swap(tmp);
}

}  // namespace

SuffixArray::SuffixArray(std::vector<std::int32_t> text) : text_(std::move(text)) {
    const int n = size();
    sa_.resize(static_cast<size_t>(n));
    lcp_.assign(static_cast<size_t>(n), 0);
    if (n == 0) return;
    // Initial ranks: symbols compressed to 1..k (0 is reserved for "past the end").
    std::vector<std::int32_t> symbols(text_);
    std::sort(symbols.begin(), symbols.end());
    symbols.erase(std::unique(symbols.begin(), symbols.end()), symbols.end());
    std::vector<std::int32_t> rank(static_cast<size_t>(n)), next(static_cast<size_t>(n)), tmp;
    for (int i = 0; i < n; ++i)
        rank[static_cast<size_t>(i)] =
            1 + static_cast<std::int32_t>(std::lower_bound(symbols.begin(), symbols.end(), text_[static_cast<size_t>(i)]) -
                                          symbols.begin());
    int classes = static_cast<int>(symbols.size()) + 1;
    std::iota(sa_.begin(), sa_.end(), 0);
    auto rank_at = [&](std::int64_t p) { return p < n ? rank[static_cast<size_t>(p)] : 0; };
    for (std::int64_t h = 1;; h *= 2) {
        // Sort by (rank[i], rank[i+h]) with two counting-sort passes (LSD radix).
        counting_sort(sa_, tmp, classes, [&](std::int32_t i) { return rank_at(i + h); });
        counting_sort(sa_, tmp, classes, [&](std::int32_t i) { return rank_at(i); });
        next[static_cast<size_t>(sa_[0])] = 1;
        for (int r = 1; r < n; ++r) {
            const auto a = sa_[static_cast<size_t>(r - 1)], b = sa_[static_cast<size_t>(r)];
            const bool same = rank_at(a) == rank_at(b) && rank_at(a + h) == rank_at(b + h);
            next[static_cast<size_t>(b)] = next[static_cast<size_t>(a)] + (same ? 0 : 1);
        }
        rank.swap(next);
        classes = rank[static_cast<size_t>(sa_[static_cast<size_t>(n - 1)])] + 1;
        if (classes - 1 == n || h >= n) break;
    }
    // Kasai: LCP of each suffix with its predecessor in sorted order.
    std::vector<std::int32_t> inv(static_cast<size_t>(n));
    for (int r = 0; r < n; ++r) inv[static_cast<size_t>(sa_[static_cast<size_t>(r)])] = r;
    int k = 0;
    for (int i = 0; i < n; ++i) {
        const int r = inv[static_cast<size_t>(i)];
        if (r == 0) {
            k = 0;
            continue;
        }
        const int j = sa_[static_cast<size_t>(r - 1)];
        while (i + k < n && j + k < n && text_[static_cast<size_t>(i + k)] == text_[static_cast<size_t>(j + k)]) ++k;
        lcp_[static_cast<size_t>(r)] = k;
        if (k > 0) --k;
    }
}

SuffixArray::SuffixArray(std::vector<std::int32_t> text, std::vector<std::int32_t> sa,
                         std::vector<std::int32_t> lcp)
    : text_(std::move(text)), sa_(std::move(sa)), lcp_(std::move(lcp)) {
    MOFRAG_ASSERT(sa_.size() == text_.size() && lcp_.size() == text_.size());
}

SuffixArray::Range SuffixArray::refine(Range r, int depth, std::int32_t c) const {
    // Within r every suffix shares `depth` symbols, so they are sorted by the symbol at depth.
    auto key = [&](int row) { return symbol_at(sa_[static_cast<size_t>(row)] + depth); };
    int lo = r.lo, hi = r.hi;
    while (lo < hi) {  // first row with key >= c
        const int mid = lo + (hi - lo) / 2;
        if (key(mid) < c) lo = mid + 1; else hi = mid;
    }
    const int first = lo;
    hi = r.hi;
    while (lo < hi) {  // first row with key > c
        const int mid = lo + (hi - lo) / 2;
        if (key(mid) <= c) lo = mid + 1; else hi = mid;
    }
    return {first, lo};
}

SuffixArray::Range SuffixArray::find(std::span<const std::int32_t> pattern) const {
    Range r{0, size()};
    for (size_t k = 0; k < pattern.size() && !r.empty(); ++k) r = refine(r, static_cast<int>(k), pattern[k]);
    return r;
}

std::vector<SuffixArray::Range> SuffixArray::prefix_ranges(std::span<const std::int32_t> pattern) const {
    std::vector<Range> out;
    Range r{0, size()};
    for (size_t k = 0; k < pattern.size(); ++k) {
        r = refine(r, static_cast<int>(k), pattern[k]);
        if (r.empty()) break;
        out.push_back(r);
    }
    return out;
}

bool SuffixArray::valid() const {
    const int n = size();
    if (static_cast<int>(sa_.size()) != n || static_cast<int>(lcp_.size()) != n) return false;
    std::vector<char> seen(static_cast<size_t>(n), 0);
    for (auto p : sa_) {
        if (p < 0 || p >= n || seen[static_cast<size_t>(p)]) return false;
        seen[static_cast<size_t>(p)] = 1;
    }
    for (int r = 1; r < n; ++r) {
        const int a = sa_[static_cast<size_t>(r - 1)], b = sa_[static_cast<size_t>(r)];
        const int l = lcp_[static_cast<size_t>(r)];
        if (l < 0 || a + l > n || b + l > n) return false;
        for (int k = 0; k < l; ++k)
            if (text_[static_cast<size_t>(a + k)] != text_[static_cast<size_t>(b + k)]) return false;
        if (symbol_at(a + l) >= symbol_at(b + l)) return false;  // strictly sorted, prefix lcp exact
    }
    return true;
}

}  // namespace mofrag::synth
