#pragma once
#include <Eigen/Core>
#include <array>
#include <memory>
#include <optional>

#include "viewer/view_state.h"

namespace mofrag::viewer {

/// Orbit camera around a target point. Display space is right-handed with +Y up and the
/// face looking down +Z (towards the default camera).
struct Camera {
    Eigen::Vector3f target = Eigen::Vector3f::Zero();  ///< orbit centre, mm
    float distance_mm = 400;   ///< eye to target, mm
    float yaw_deg = 0;         ///< rotation about +Y; 0 = looking along -Z
    float pitch_deg = 0;       ///< elevation, degrees, clamped to ±89
    float fov_y_deg = 30;      ///< vertical field of view
    /// A camera that frames the mesh and markers of `s` (front view), or the default if empty.
    static Camera framing(const ViewState& s);
    Eigen::Vector3f eye() const;
    /// 4 × 4 view and projection matrices (column-major, OpenGL conventions).
    Eigen::Matrix4f view() const;
    Eigen::Matrix4f projection(float aspect) const;
};

/// Colour of a marker state (RGB 0..1): measured green, predicted yellow, filled blue,
/// rejected magenta, occluded red.
std::array<float, 3> state_color(SampleState s);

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
