#pragma once
// The one table between Festival's phone set (radio, as kal_diphone and cmu_us_slt_arctic_hts
// speak and the corpus labels) and the ARPAbet of the CMU dictionary (what PocketSphinx's US
// English model knows). The README shows the same table.
#include <optional>
#include <string>
#include <vector>

namespace mofrag::align {

/// One row of the table.
struct PhoneMapping {
    const char* festival;  ///< radio phone name, lower case ("ax", "pau")
    const char* arpabet;   ///< CMU/ARPAbet phones it is written as, space-separated ("AH", "AH L", "SIL")
    const char* note;      ///< why, where the sets differ; empty when they agree
};

/// Every Festival phone of the radio set with its ARPAbet spelling, in Festival's order.
const std::vector<PhoneMapping>& phone_table();

/// ARPAbet phones (no stress digits) for a sequence of Festival phones; silences
/// ("pau", "h#", "brth") are dropped. Throws mofrag::Error naming an unknown phone.
std::vector<std::string> arpabet_of(const std::vector<std::string>& festival_phones);

/// Festival phone for one ARPAbet phone, stress digit allowed ("AH0" → "ax", "ER0" → "axr",
/// "AH1" → "ah", "T" → "t"); a Festival phone name (any case) is returned as itself.
/// std::nullopt for a name in neither set.
std::optional<std::string> festival_of(const std::string& phone);

}  // namespace mofrag::align
