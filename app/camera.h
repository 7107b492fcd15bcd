// app/camera.h — the orbit camera of the sculpting application and of `vclay render`.
// World +z is up (scenes put their bases under the clay). The camera looks at `target`
// from `distance` away, turned `yaw` degrees about +z and raised `pitch` degrees.
#pragma once
#include <glm/mat4x4.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace vclay::app {

struct Ray {
  glm::dvec3 origin{0.0};
  glm::dvec3 dir{0.0, 0.0, -1.0};  // unit
};

struct Camera {
  glm::dvec3 target{0.0};
  double yaw = -55.0;       // degrees about +z; 0 looks along −x (eye on +x)
  double pitch = 25.0;      // degrees above the horizontal, in [−89, 89]
  double distance = 60.0;   // world units, > 0
  double fov = 35.0;        // vertical field of view, degrees

  glm::dvec3 eye() const;
  glm::dvec3 forward() const;  // unit, from the eye toward the target
  glm::dvec3 right() const;    // unit, screen right
  glm::dvec3 up() const;       // unit, screen up
  glm::mat4 view() const;
  glm::mat4 projection(double aspect) const;  // near/far follow the distance

  // Blender-like navigation, in pixels of a viewport `height` pixels high.
  void orbit(double dx, double dy);                  // 0.4° per pixel
  void pan(double dx, double dy, double height);     // the target follows the cursor
  void zoom(double wheel);                           // one notch ≈ 10 %
  // Looks at the box [lo, hi] from the current direction so that it fills the view. With a
  // viewport (width × height pixels) whose left `left` pixels a side panel covers, it fills
  // and is centred in the rest.
  void frame(const glm::dvec3& lo, const glm::dvec3& hi, double left = 0.0, double width = 0.0, double height = 0.0);

  // The ray through pixel (x, y) (origin top-left, y down) of a width × height viewport.
  Ray ray(double x, double y, double width, double height) const;
};

}  // namespace vclay::app
