#include "core/marker_layout.h"

#include <array>

namespace mofrag {

namespace {
constexpr std::array<std::pair<MarkerGroup, std::string_view>, 10> kGroupNames{{
    {MarkerGroup::Forehead, "forehead"},
    {MarkerGroup::Brow, "brow"},
    {MarkerGroup::Nose, "nose"},
    {MarkerGroup::Cheek, "cheek"},
    {MarkerGroup::LipUpper, "lip_upper"},
    {MarkerGroup::LipLower, "lip_lower"},
    {MarkerGroup::Chin, "chin"},
    {MarkerGroup::Jaw, "jaw"},
    {MarkerGroup::Jig, "jig"},
    {MarkerGroup::Other, "other"},
}};
}  // namespace

std::string_view group_name(MarkerGroup g) {
    for (const auto& [group, name] : kGroupNames)
        if (group == g) return name;
    return "other";
}

std::optional<MarkerGroup> group_from_name(std::string_view name) {
    for (const auto& [group, n] : kGroupNames)
        if (n == name) return group;
    return std::nullopt;
}

MarkerLayout::MarkerLayout(std::vector<MarkerInfo> markers) {
    for (auto& m : markers) add(std::move(m));
}

MarkerLayout MarkerLayout::from_names(const std::vector<std::string>& names) {
    MarkerLayout layout;
    for (const auto& n : names) layout.add({n, MarkerGroup::Other, std::nullopt});
    return layout;
}

bool MarkerLayout::add(MarkerInfo m) {
    if (by_name_.count(m.name)) return false;
    by_name_.emplace(m.name, size());
    markers_.push_back(std::move(m));
    return true;
}

std::optional<int> MarkerLayout::index_of(std::string_view name) const {
    auto it = by_name_.find(std::string(name));
    if (it == by_name_.end()) return std::nullopt;
    return it->second;
}

std::vector<std::string> MarkerLayout::names() const {
    std::vector<std::string> out;
    out.reserve(markers_.size());
    for (const auto& m : markers_) out.push_back(m.name);
    return out;
}

std::vector<int> MarkerLayout::indices_in(MarkerGroup g) const {
    std::vector<int> out;
    for (int i = 0; i < size(); ++i)
        if (markers_[static_cast<size_t>(i)].group == g) out.push_back(i);
    return out;
}

std::vector<int> name_mapping(const MarkerLayout& from, const MarkerLayout& to) {
    std::vector<int> map(static_cast<size_t>(to.size()), -1);
    for (int i = 0; i < to.size(); ++i)
        if (auto j = from.index_of(to[i].name)) map[static_cast<size_t>(i)] = *j;
    return map;
}

}  // namespace mofrag
