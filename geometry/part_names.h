#pragma once
// What a mesh part's name says it is: the one reading of OBJ group / material names
// ("M_Teeth", "EyeLeft_Sclera", "lower_gums", …) that the part rules, the live face and the
// renderer share. Words are matched anywhere in the name, in any case.
#include <string_view>

namespace mofrag::geometry {

/// The words found in a part name.
struct PartClass {
    bool eye = false;        ///< "eye" (also in "eyeball", "eyelid", "eyelash")
    bool eyeball = false;    ///< "eyeball"
    bool pupil = false, iris = false, sclera = false, cornea = false, lacrimal = false;
    bool occlusion = false;  ///< "occlusion" (an eye's shadow shell)
    bool tear = false;       ///< "tear"
    bool blend = false;      ///< "blend" (an eye blend shell)
    bool teeth = false;      ///< "teeth" or "tooth"
    bool gum = false, tongue = false;
    bool mouth = false;      ///< "mouth"
    bool lash = false;       ///< "lash"
    bool lid = false, brow = false, socket = false;  ///< skin words: eyelids, eyebrows, eye sockets
    bool lower = false;      ///< "lower", "jaw" or "mandib": rides the jaw
    bool upper = false;      ///< "upper" or "maxill": rides the head

    /// Not skin: an eye, mouth or lash word (eye, teeth, tooth, gum, tongue, iris, sclera,
    /// lash, cornea, lacrimal, pupil) without a skin word (lid, brow, socket).
    bool non_skin() const {
        return !(lid || brow || socket) &&
               (eye || teeth || gum || tongue || iris || sclera || lash || cornea || lacrimal || pupil);
    }
    /// Teeth, gums or tongue.
    bool oral() const { return teeth || gum || tongue; }
    /// An eye shell that is not drawn: cornea, lacrimal fluid, occlusion, tear line, eye blend.
    bool hidden_eye() const { return cornea || lacrimal || occlusion || tear || (eye && blend); }
};

/// The words of `name` (any case).
PartClass classify_part(std::string_view name);

}  // namespace mofrag::geometry
