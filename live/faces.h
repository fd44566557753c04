#pragma once
// Face bindings from the command line's face options: the built-in procedural rig, a rig
// folder (a neutral OBJ with ARKit shapes), or a bare OBJ with a layout JSON.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "deform/face_binding.h"
#include "live/engine.h"
#include "sim/face_rig.h"

namespace mofrag::live {

/// The binding of a rig: its skin markers at their vertices, its jig at jig_rest (mesh space).
deform::FaceBinding rig_binding(const sim::FaceRig& rig);

/// The face for `rig` ("procedural", a rig folder with an optional `layout`, or "none") or,
/// when `mesh` is given, that OBJ bound by `layout` (required then) or, when `binding` is
/// given, the face of that binding file (`mofrag bind`: its mesh in mm, skin markers, jig at
/// rest, retargeting warp; `mesh` and `layout` must not be given with it). Returns null for
/// "none". Throws UsageError / IoError / FormatError.
std::shared_ptr<const deform::FaceBinding> load_face(const std::string& rig,
                                                     const std::optional<std::filesystem::path>& mesh,
                                                     const std::optional<std::filesystem::path>& layout,
                                                     const std::optional<std::filesystem::path>& binding = std::nullopt);

/// Throws FormatError (naming `source` and up to 8 missing names) unless `layout` (a take's
/// or a feed's markers) has every skin and jig marker of `face`; `face_source` names the
/// face (a binding file) in the message.
void require_face_markers(const deform::FaceBinding& face, const MarkerLayout& layout, const std::string& source,
                          const std::string& face_source);

/// An engine with `face` when the source's markers drive it, else markers only with the
/// reason in *note (fewer than 3 shared marker names, a deformer that cannot be built).
std::unique_ptr<Engine> make_engine(const MarkerLayout& layout, double rate_hz, const EngineOptions& options,
                                    std::shared_ptr<const deform::FaceBinding> face, const Clock* clock,
                                    std::string* note);

}  // namespace mofrag::live
