#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace mofrag {

/// Anatomical group of a marker; drives triangulation (never across the mouth), rigid
/// removal (jig, forehead, nose) and evaluation (lips).
enum class MarkerGroup { Forehead, Brow, Nose, Cheek, LipUpper, LipLower, Chin, Jaw, Jig, Other };

/// Lower-case snake name of a group as used in layout files ("lip_upper").
std::string_view group_name(MarkerGroup g);
/// Inverse of group_name; std::nullopt for an unknown name.
std::optional<MarkerGroup> group_from_name(std::string_view name);

/// One marker: its label (identity), group and the mesh vertex it sits on, if bound.
struct MarkerInfo {
    std::string name;
    MarkerGroup group = MarkerGroup::Other;
    std::optional<int> vertex;  ///< index into a Mesh's V, if bound
};

/// The set of markers of a take or a rig, in a fixed row order. Identity is the name:
/// use index_of() to map between layouts whose order differs.
class MarkerLayout {
public:
    MarkerLayout() = default;
    explicit MarkerLayout(std::vector<MarkerInfo> markers);
    /// Convenience: names only, all in group Other.
    static MarkerLayout from_names(const std::vector<std::string>& names);

    int size() const { return static_cast<int>(markers_.size()); }
    bool empty() const { return markers_.empty(); }
    const MarkerInfo& operator[](int i) const { return markers_[static_cast<size_t>(i)]; }
    MarkerInfo& operator[](int i) { return markers_[static_cast<size_t>(i)]; }
    const std::vector<MarkerInfo>& markers() const { return markers_; }

    /// Appends a marker; its name must not already be present (returns false if it is).
    bool add(MarkerInfo m);
    /// Row of the marker with this exact name, or std::nullopt.
    std::optional<int> index_of(std::string_view name) const;
    std::vector<std::string> names() const;
    /// Rows of every marker in group g, in row order.
    std::vector<int> indices_in(MarkerGroup g) const;

    /// Optional control triangulation over marker rows (#triangles × 3); empty if none.
    Eigen::MatrixX3i triangles;

private:
    std::vector<MarkerInfo> markers_;
    std::unordered_map<std::string, int> by_name_;
};

/// For each marker of `to`, the row of the same-named marker in `from` (or -1 if absent).
std::vector<int> name_mapping(const MarkerLayout& from, const MarkerLayout& to);

}  // namespace mofrag
