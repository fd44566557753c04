#pragma once
#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "viewer/view_state.h"

namespace mofrag::viewer {

/// Which way is up in display space: auto = from the data (rule at Camera::framing).
enum class UpAxis { Auto, Y, Z };
/// "auto", "y", "z"; std::nullopt for another name.
std::optional<UpAxis> up_axis_from_name(std::string_view name);
/// Where the default camera stands: in front of the face, at its left side (the subject's
/// left, a profile facing the image's left), or half-way between (45°).
enum class CameraView { Front, Side, ThreeQuarter };
/// "front", "side", "three-quarter"; std::nullopt for another name.
std::optional<CameraView> camera_view_from_name(std::string_view name);

/// Orbit camera around a target point in display space (the producer's space: capture space
/// for takes and feeds, mesh space for a point cache). At yaw = pitch = 0 the eye is at
/// target + distance · front, looking back along -front with `up` up.
struct Camera {
    Eigen::Vector3f target = Eigen::Vector3f::Zero();  ///< orbit centre, mm
    float distance_mm = 400;   ///< eye to target, mm
    float yaw_deg = 0;         ///< rotation about `up`; 0 = in front, 90 = at the subject's left
    float pitch_deg = 0;       ///< elevation, degrees, clamped to ±89
    float fov_y_deg = 30;      ///< vertical field of view
    Eigen::Vector3f up = Eigen::Vector3f::UnitY();     ///< display-space up, unit
    Eigen::Vector3f front = Eigen::Vector3f::UnitZ();  ///< the way the face looks, unit, ⟂ up
    /// A camera that frames the face of `s` (the posed mesh's bounding box; without a mesh the
    /// markers', leaving out markers more than 4 median distances from the median), seen from
    /// `view`; the default camera if `s` is empty. Up and front (UpAxis::Auto):
    /// 1. a posed mesh (a face driven in head space, placed by mesh_pose): up = pose · (+Y),
    ///    front = pose · (+Z), the mesh convention (+Y up, the face looks along +Z);
    /// 2. else, when the layout names forehead / brow and chin / lower-lip markers, up = the
    ///    display axis (±X, ±Y, ±Z) nearest to the way from the lower ones to the upper ones;
    /// 3. else ViewState::up when the producer sets it (takes and feeds: capture space, Z-up),
    ///    else +Y or +Z, whichever is nearer to the longest principal axis of the mesh (of the
    ///    markers without one);
    /// 4. front, when rule 1 did not give it: for a mesh in its own space (no mesh_pose), +Z
    ///    with +Y up and −Y with +Z up; otherwise the horizontal (⟂ up) principal axis of least
    ///    spread of the points framed, pointing the way they bulge (a face is convex: its
    ///    middle stands out in front of its edges).
    /// UpAxis::Y / Z force up (+Y / +Z of display space); front then follows rules 1 and 4.
    static Camera framing(const ViewState& s, UpAxis up_axis = UpAxis::Auto, CameraView view = CameraView::Front);
    Eigen::Vector3f eye() const;
    /// 4 × 4 view and projection matrices (column-major, OpenGL conventions).
    Eigen::Matrix4f view() const;
    Eigen::Matrix4f projection(float aspect) const;
};

/// Colour of a marker state (RGB 0..1): measured green, predicted yellow, filled blue,
/// rejected magenta, occluded red.
std::array<float, 3> state_color(SampleState s);

/// The skin's colour (part_color of an unnamed part).
inline constexpr std::array<float, 3> kSkinColor = {0.80f, 0.66f, 0.58f};

/// How a mesh part is drawn, from its OBJ group or material name (case-insensitive) and its
/// material's diffuse colour (Mesh::group_diffuse, the .mtl's Kd) when the file gives one.
struct PartLook {
    std::array<float, 3> rgb = kSkinColor;  ///< RGB 0..1
    /// False for a transparent layer, left out: cornea, tear film (lacrimal), eye occlusion and
    /// eye blend (a scanned head's shadow and wet layers over the eyeball).
    bool drawn = true;
    /// An eyeball part (sclera, iris, pupil, eyeball): drawn as an eye. Each eyeball (the eye
    /// parts' pieces about one centre) is coloured by where its faces look from that centre:
    /// within kPupilDeg of the mesh's front (+Z) the pupil, to kIrisDeg the iris, beyond the
    /// sclera (the colours of the mesh's pupil, iris and sclera parts, else black, brown and
    /// white). A scanned head's iris sits inside the sclera's shell behind a cornea that only
    /// a transparent material shows; so its eyes read as eyes opaque.
    bool eye = false;
};
/// Rule for PartLook: transparent names (cornea, lacrimal, occlusion, eye…blend, tear) are not
/// drawn; teeth / tooth ivory; gum / tongue a mouth's pink; lash a lash's dark brown; sclera and
/// eyeball white, iris brown, pupil black (all three eye parts); any other name (and no name)
/// skin. `diffuse`, when given, is the colour instead.
PartLook part_look(std::string_view group_name, const std::optional<std::array<float, 3>>& diffuse = std::nullopt);
/// part_look(group_name).rgb.
std::array<float, 3> part_color(std::string_view group_name);
/// Angles from an eyeball's front (degrees) of the pupil's and the iris's rims (PartLook::eye).
inline constexpr double kPupilDeg = 9, kIrisDeg = 24;

/// What to draw.
struct RenderOptions {
    bool mesh = true;           ///< shaded face mesh
    bool wireframe = false;     ///< mesh edges on top of (or instead of) the shading
    bool markers = true;        ///< markers as shaded spheres (occluded ones as hollow rings)
    bool triangulation = true;  ///< control triangulation edges between markers
    bool control_surface = false;  ///< Bézier control surface as iso-lines of each cubic sub-patch
    int surface_steps = 3;      ///< iso-lines per sub-patch edge (1..32)
    bool head_axes = true;      ///< head frame axes (x red, y green, z blue)
    float marker_radius_mm = 0; ///< 0 = chosen from the scene size
    int highlight_marker = -1;  ///< row drawn with a white halo, -1 = none
    std::array<float, 3> background = {0.13f, 0.14f, 0.16f};
    bool valid(std::string* why) const;
};

/// OpenGL 3.3 core renderer of a ViewState. Needs a current context for its whole life
/// (construct, draw and destroy on the same thread). Buffers are reused between frames.
class Renderer {
public:
    Renderer();
    ~Renderer();
    Renderer(const Renderer&) = delete;
    Renderer& operator=(const Renderer&) = delete;
    /// Clears the bound framebuffer's `width × height` viewport (pixels) and draws `s`.
    void draw(const ViewState& s, const Camera& camera, int width, int height,
              const RenderOptions& options);
    /// Projects display-space point p (mm) to window pixels (origin top-left) for the last
    /// draw's camera and viewport; std::nullopt if behind the camera.
    std::optional<Eigen::Vector2f> project(const Eigen::Vector3f& p) const;
    /// Wall time the last draw() spent uploading mesh positions and normals, ms (0 if none).
    double last_upload_ms() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace mofrag::viewer
