#pragma once
// --units of the commands that write a point cache: mm, cm, m, or the mesh's own units.
#include <filesystem>
#include <optional>
#include <string>

namespace mofrag::app {

/// The units a point cache is written in.
struct Pc2Units {
    double mm_per_unit = 1;  ///< positions (mm) are divided by it
    std::string name = "mm";
    std::string note;        ///< one line when `mesh` had to fall back to mm, else empty
};

/// `units`: mm | cm | m | mesh. `mesh` takes the OBJ's units from `binding` (its mesh_units_mm,
/// as `mofrag bind` decided them); a mesh known to be in mm (`mesh_in_mm`, the procedural rig)
/// gives mm; otherwise the units are not known: mm with a note. Throws UsageError for another
/// word, IoError / FormatError for an unreadable binding.
Pc2Units pc2_units(const std::string& units, const std::optional<std::string>& binding, bool mesh_in_mm);

/// OUT.head.csv beside OUT.pc2.
std::filesystem::path head_csv_beside(const std::filesystem::path& pc2);

}  // namespace mofrag::app
