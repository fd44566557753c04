#include "app/pc2_units.h"

#include "bind/binding_file.h"
#include "core/error.h"

namespace mofrag::app {

Pc2Units pc2_units(const std::string& units, const std::optional<std::string>& binding, bool mesh_in_mm) {
    Pc2Units u;
    u.name = units;
    if (units == "mm") return u.mm_per_unit = 1, u;
    if (units == "cm") return u.mm_per_unit = 10, u;
    if (units == "m") return u.mm_per_unit = 1000, u;
    if (units != "mesh") throw UsageError("--units must be mm, cm, m or mesh, not '" + units + "'");
    if (binding) {
        const double mm = bind::read_binding(*binding).mesh_units_mm;
        u.mm_per_unit = mm;
        u.name = mm == 1 ? "mm" : mm == 10 ? "cm" : mm == 1000 ? "m" : std::to_string(mm) + " mm";
        return u;
    }
    u.name = "mm";
    if (!mesh_in_mm) u.note = "the mesh's units are not known without --binding: the point cache is in mm (--units cm|m to change)";
    return u;
}

std::filesystem::path head_csv_beside(const std::filesystem::path& pc2) {
    std::filesystem::path p = pc2;
    p.replace_extension(".head.csv");
    return p;
}

}  // namespace mofrag::app
