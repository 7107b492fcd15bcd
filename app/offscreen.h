// app/offscreen.h — an OpenGL 3.3 core context with no window and no X server: EGL on Mesa's
// surfaceless platform (EGL_PLATFORM_SURFACELESS_MESA), drawing into a framebuffer object
// (4× multisampled when the driver allows, resolved on read).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace vclay::app {

class Offscreen {
 public:
  Offscreen() = default;
  ~Offscreen();
  Offscreen(const Offscreen&) = delete;
  Offscreen& operator=(const Offscreen&) = delete;

  // Makes the context current and the framebuffer (bound for drawing); false with `error` set.
  bool create(int width, int height, std::string* error);
  // The pixels drawn so far, RGBA8, top row first.
  std::vector<std::uint8_t> read_rgba();
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
  unsigned fbo_ = 0, colour_ = 0, depth_ = 0;            // drawn into (multisampled when samples_ > 0)
  unsigned resolve_fbo_ = 0, resolve_colour_ = 0;        // read from
  int samples_ = 0;
  int width_ = 0, height_ = 0;
};

// Writes RGBA8 pixels (top row first) as a PNG (stb_image_write); an error message, or "".
std::string write_png(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgba);

}  // namespace vclay::app
