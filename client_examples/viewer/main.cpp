// kudaku-view: a live 3D viewer of a running kudaku-server (docs/viewer.md). Subscribes to
// BodyTopology, BodyState, SimStatus and ToolFeedback; each frame it takes whatever arrived
// (non-blocking: it never waits on, nor slows, the server) and draws masses, springs coloured by
// state, tools, their force vectors and the floor with legacy OpenGL (GLFW), plus a cairo-drawn
// text overlay. --screenshot writes the framebuffer as a PNG after --after seconds and exits.
#include "viewer/camera.hpp"
#include "viewer/viewer_model.hpp"

#include "kudaku_client/clock.hpp"
#include "kudaku_client/dds_options.hpp"
#include "kudaku_client/signals.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>
#include <GLFW/glfw3.h>
#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <string>
#include <vector>

namespace {

using namespace kudaku;
using viewer::Body;
using viewer::OrbitCamera;
using viewer::ViewerModel;
namespace kd = kudaku::dds;

constexpr int kExitOk = 0, kExitUsage = 1, kExitDds = 2, kExitDisplay = 3, kExitOutput = 4;

// GLFW's last error while the display is being opened (reported only if it never opens).
std::string g_display_error;

// Opens the display (glfwInit). A display named by DISPLAY that does not answer yet, such as an
// Xvfb started in the background just before (docs/viewer.md), is tried again every 100 ms for
// up to kDisplayWaitS; with DISPLAY unset or after that, the error names the display.
constexpr double kDisplayWaitS = 5.0;
bool open_display() {
  glfwSetErrorCallback([](int code, const char* what) {
    g_display_error = "GLFW error " + std::to_string(code) + ": " + what;
  });
  const char* d = std::getenv("DISPLAY");
  const bool named = d != nullptr && *d != '\0';
  const int tries = named ? static_cast<int>(kDisplayWaitS / 0.1) : 0;
  for (int i = 0;; ++i) {
    if (glfwInit()) return true;
    if (i >= tries || client::stop_requested()) break;
    if (i == 0)
      std::fprintf(stderr, "kudaku-view: display %s does not answer yet; waiting up to %.0f s\n", d,
                   kDisplayWaitS);
    ::usleep(100'000);
  }
  std::fprintf(stderr, "kudaku-view: %s\nkudaku-view: cannot initialise GLFW (DISPLAY=%s): no display?\n",
               g_display_error.c_str(), named ? d : "(unset)");
  return false;
}

// The colours of server/render/render.hpp (MODEL.md, "Drawing"), repeated here because a client
// does not link kudaku_render (it links the physics core). tests/viewer checks these values.
struct Rgb {
  float r, g, b;
};
constexpr Rgb kBackground{0.08f, 0.09f, 0.11f};
constexpr Rgb kElasticColour{0.0f, 0.78f, 0.82f};   // cyan / blue-green
constexpr Rgb kYieldedColour{0.92f, 0.12f, 0.10f};  // red
constexpr Rgb kToolColour{0.70f, 0.70f, 0.76f};     // elastic springs of a tool body
constexpr Rgb kMassColour{0.85f, 0.87f, 0.90f};
constexpr Rgb kToolMassColour{0.95f, 0.75f, 0.30f};
constexpr Rgb kForceColour{1.0f, 0.85f, 0.10f};
constexpr Rgb kFloorColour{0.20f, 0.19f, 0.16f};
constexpr Rgb kGridColour{0.34f, 0.32f, 0.27f};
// Solids (docs/viewer.md, "Solids"): the outside of a body, the faces a break exposed, the tint
// of yielded material and a tool's surface, before lighting.
constexpr Rgb kSurfaceColour{0.62f, 0.70f, 0.78f};  // pale steel blue
constexpr Rgb kCrackColour{0.96f, 0.62f, 0.16f};    // amber
constexpr Rgb kToolSurfaceColour{0.70f, 0.70f, 0.76f};
constexpr float kYieldedTint = 0.55f;               // share of kYieldedColour at a yielded mass

enum class DrawMode { kSolid, kWire, kBoth };
const char* draw_mode_name(DrawMode m) {
  return m == DrawMode::kSolid ? "solid" : m == DrawMode::kWire ? "wire" : "both";
}

struct Options {
  client::DdsOptions dds;
  std::string screenshot;
  double after_s = 2.0;
  int width = 1024, height = 768;
  double floor_height_m = 0.0;
  bool no_floor = false;
  bool no_overlay = false;
  DrawMode draw = DrawMode::kSolid;
  int nice = 10;
};

struct Input {
  OrbitCamera camera;
  bool user_moved = false;
  bool reframe = false;
  bool left = false, right = false;
  double last_x = 0, last_y = 0;
  DrawMode draw = DrawMode::kSolid;
};

Input* input_of(GLFWwindow* w) { return static_cast<Input*>(glfwGetWindowUserPointer(w)); }

void on_mouse_button(GLFWwindow* w, int button, int action, int) {
  Input* in = input_of(w);
  const bool down = action == GLFW_PRESS;
  if (button == GLFW_MOUSE_BUTTON_LEFT) in->left = down;
  if (button == GLFW_MOUSE_BUTTON_RIGHT || button == GLFW_MOUSE_BUTTON_MIDDLE) in->right = down;
  glfwGetCursorPos(w, &in->last_x, &in->last_y);
}

void on_cursor(GLFWwindow* w, double x, double y) {
  Input* in = input_of(w);
  const double dx = x - in->last_x, dy = y - in->last_y;
  in->last_x = x;
  in->last_y = y;
  if (in->left) {
    in->camera.orbit(dx, dy);
    in->user_moved = true;
  } else if (in->right) {
    int fw = 0, fh = 0, ww = 0, wh = 0;
    glfwGetFramebufferSize(w, &fw, &fh);
    glfwGetWindowSize(w, &ww, &wh);
    in->camera.pan(dx, dy, wh > 0 ? wh : fh);
    in->user_moved = true;
  }
}

void on_scroll(GLFWwindow* w, double, double yoff) {
  input_of(w)->camera.zoom(yoff);
  input_of(w)->user_moved = true;
}

void on_key(GLFWwindow* w, int key, int, int action, int) {
  if (action != GLFW_PRESS) return;
  if (key == GLFW_KEY_F || key == GLFW_KEY_R) input_of(w)->reframe = true;
  if (key == GLFW_KEY_W) {  // solid -> wire frame -> both -> solid
    DrawMode& d = input_of(w)->draw;
    d = d == DrawMode::kSolid ? DrawMode::kWire : d == DrawMode::kWire ? DrawMode::kBoth : DrawMode::kSolid;
  }
  if (key == GLFW_KEY_Q || key == GLFW_KEY_ESCAPE) glfwSetWindowShouldClose(w, GLFW_TRUE);
}

// A round step (1, 2 or 5 times a power of ten) near `x`.
double nice_step(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  const double m = x / p;
  return (m < 1.5 ? 1 : m < 3.5 ? 2 : m < 7.5 ? 5 : 10) * p;
}

// The box to frame: per axis the 2nd..98th percentile of the drawn masses, widened by 15% of
// its size on each side, so that a few masses flung far away (a smash) do not shrink the scene
// to a dot. False when there are no masses.
bool bounds(const std::vector<const Body*>& bodies, std::array<double, 3>& lo,
            std::array<double, 3>& hi) {
  std::array<std::vector<double>, 3> v;
  for (const Body* b : bodies)
    for (std::size_t i = 0; i + 2 < b->position.size(); i += 3) {
      const float* p = &b->position[i];
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
      for (int k = 0; k < 3; ++k) v[k].push_back(p[k]);
    }
  if (v[0].empty()) return false;
  for (int k = 0; k < 3; ++k) {
    std::sort(v[k].begin(), v[k].end());
    const std::size_t n = v[k].size();
    const double a = v[k][n * 2 / 100], b = v[k][(n - 1) - n * 2 / 100];
    lo[k] = a - 0.15 * (b - a);
    hi[k] = b + 0.15 * (b - a);
  }
  return true;
}

// Vertex and colour arrays reused frame to frame (legacy client-side arrays).
struct Batch {
  std::vector<float> xyz, rgb;
  void clear() {
    xyz.clear();
    rgb.clear();
  }
  void add(const float* p, Rgb c, float dim) {
    xyz.insert(xyz.end(), p, p + 3);
    rgb.insert(rgb.end(), {c.r * dim, c.g * dim, c.b * dim});
  }
  void draw(GLenum mode) const {
    if (xyz.empty()) return;
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, xyz.data());
    glColorPointer(3, GL_FLOAT, 0, rgb.data());
    glDrawArrays(mode, 0, static_cast<GLsizei>(xyz.size() / 3));
    glDisableClientState(GL_COLOR_ARRAY);
    glDisableClientState(GL_VERTEX_ARRAY);
  }
};

// Lit, smooth-shaded triangles: positions, per-vertex normals and colours, reused frame to frame.
// The lighting is computed here (a key light from above one side, a head light from the eye and
// an ambient share), so the picture is the same on any OpenGL.
struct SolidBatch {
  std::vector<float> xyz, rgb;
  std::vector<float> normal;   // per mass and kind (outside, crack): 6 floats a mass
  std::vector<float> yielded;  // per mass: 1 if a spring at it yielded
  std::size_t triangles = 0;
  void clear() {
    xyz.clear();
    rgb.clear();
    triangles = 0;
  }

  // Appends body b's surface: normals from the deformed positions, averaged over the triangles
  // of a kind at each mass (crack faces and the outside are shaded apart, so the edge of a crack
  // stays sharp).
  void add(const Body& b, const client::BodySurfaceMesh& s, const std::array<double, 3>& eye,
           float dim) {
    const std::size_t n = b.mass_count;
    normal.assign(6 * n, 0.0f);
    yielded.assign(n, 0.0f);
    for (std::size_t i = 0; i < b.spring_a.size(); ++i)
      if (b.spring_state[i] == kudaku_SPRING_YIELDED) yielded[b.spring_a[i]] = yielded[b.spring_b[i]] = 1.0f;
    const float* p = b.position.data();
    auto face_normal = [&](const client::SurfaceTri& t, float out[3]) {
      const float* a = p + 3 * t.mass[0];
      const float* c1 = p + 3 * t.mass[1];
      const float* c2 = p + 3 * t.mass[2];
      const float u[3] = {c1[0] - a[0], c1[1] - a[1], c1[2] - a[2]};
      const float v[3] = {c2[0] - a[0], c2[1] - a[1], c2[2] - a[2]};
      out[0] = u[1] * v[2] - u[2] * v[1];
      out[1] = u[2] * v[0] - u[0] * v[2];
      out[2] = u[0] * v[1] - u[1] * v[0];
    };
    for (const client::SurfaceTri& t : s.triangles()) {
      float fn[3];
      face_normal(t, fn);  // area-weighted
      const std::size_t k = t.kind == kudaku_SURFACE_CRACK ? 3 : 0;
      for (const uint32_t m : t.mass)
        for (int d = 0; d < 3; ++d) normal[6 * m + k + static_cast<std::size_t>(d)] += fn[d];
    }
    // Key light from above, to one side; the head light follows the eye.
    constexpr float kKey[3] = {0.42f, 0.28f, 0.86f};
    for (const client::SurfaceTri& t : s.triangles()) {
      const bool crack = t.kind == kudaku_SURFACE_CRACK;
      const Rgb base = b.is_tool ? kToolSurfaceColour : crack ? kCrackColour : kSurfaceColour;
      const std::size_t k = crack ? 3 : 0;
      for (const uint32_t m : t.mass) {
        const float* x = p + 3 * m;
        float nv[3] = {normal[6 * m + k], normal[6 * m + k + 1], normal[6 * m + k + 2]};
        const float len = std::sqrt(nv[0] * nv[0] + nv[1] * nv[1] + nv[2] * nv[2]);
        if (len > 0) for (float& c : nv) c /= len;
        float e[3] = {static_cast<float>(eye[0]) - x[0], static_cast<float>(eye[1]) - x[1],
                      static_cast<float>(eye[2]) - x[2]};
        const float el = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
        if (el > 0) for (float& c : e) c /= el;
        const float key = std::max(0.0f, nv[0] * kKey[0] + nv[1] * kKey[1] + nv[2] * kKey[2]);
        const float head = std::max(0.0f, nv[0] * e[0] + nv[1] * e[1] + nv[2] * e[2]);
        const float light = std::min(1.0f, 0.28f + 0.42f * key + 0.38f * head) * dim;
        Rgb c = base;
        if (yielded[m] > 0 && !b.is_tool) {
          c = {c.r + kYieldedTint * (kYieldedColour.r - c.r), c.g + kYieldedTint * (kYieldedColour.g - c.g),
               c.b + kYieldedTint * (kYieldedColour.b - c.b)};
        }
        xyz.insert(xyz.end(), x, x + 3);
        rgb.insert(rgb.end(), {c.r * light, c.g * light, c.b * light});
      }
      ++triangles;
    }
  }

  void draw() const {
    if (xyz.empty()) return;
    glEnable(GL_CULL_FACE);  // closed surfaces, counter-clockwise from outside
    glCullFace(GL_BACK);
    glShadeModel(GL_SMOOTH);
    glEnable(GL_POLYGON_OFFSET_FILL);  // a wire frame drawn over it stays visible
    glPolygonOffset(1.0f, 1.0f);
    glEnableClientState(GL_VERTEX_ARRAY);
    glEnableClientState(GL_COLOR_ARRAY);
    glVertexPointer(3, GL_FLOAT, 0, xyz.data());
    glColorPointer(3, GL_FLOAT, 0, rgb.data());
    glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(xyz.size() / 3));
    glDisableClientState(GL_COLOR_ARRAY);
    glDisableClientState(GL_VERTEX_ARRAY);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glDisable(GL_CULL_FACE);
  }
};

// Frame times [ms] of the frames drawn (the work of a frame: taking samples, drawing, reading
// back; not the pacing wait).
struct FrameTimes {
  std::vector<double> ms;
  std::string summary() const {
    if (ms.empty()) return "no frames";
    std::vector<double> v = ms;
    std::sort(v.begin(), v.end());
    auto at = [&](double q) {
      return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
    };
    char buf[160];
    std::snprintf(buf, sizeof buf, "%zu frames, frame time p50 %.2f ms, p90 %.2f ms, p99 %.2f ms, max %.2f ms",
                  v.size(), at(0.5), at(0.9), at(0.99), v.back());
    return buf;
  }
};

void draw_floor(const OrbitCamera& cam, double radius, double z, Batch& lines) {
  const double step = nice_step(std::max(radius, 1e-3) / 3.0);
  const double half = std::ceil(std::max(4.0 * radius, 6.0 * step) / step) * step;
  const double cx = std::round(cam.target[0] / step) * step;
  const double cy = std::round(cam.target[1] / step) * step;
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.0f, 1.0f);
  glColor3f(kFloorColour.r, kFloorColour.g, kFloorColour.b);
  glBegin(GL_QUADS);
  glVertex3d(cx - half, cy - half, z);
  glVertex3d(cx + half, cy - half, z);
  glVertex3d(cx + half, cy + half, z);
  glVertex3d(cx - half, cy + half, z);
  glEnd();
  glDisable(GL_POLYGON_OFFSET_FILL);
  lines.clear();
  const int n = static_cast<int>(std::lround(half / step));
  for (int i = -n; i <= n; ++i) {
    const float o = static_cast<float>(i * step);
    const float a[3] = {static_cast<float>(cx) + o, static_cast<float>(cy - half),
                        static_cast<float>(z)};
    const float b[3] = {static_cast<float>(cx) + o, static_cast<float>(cy + half),
                        static_cast<float>(z)};
    const float c[3] = {static_cast<float>(cx - half), static_cast<float>(cy) + o,
                        static_cast<float>(z)};
    const float d[3] = {static_cast<float>(cx + half), static_cast<float>(cy) + o,
                        static_cast<float>(z)};
    for (const float* p : {a, b, c, d}) lines.add(p, kGridColour, 1.0f);
  }
  glLineWidth(1.0f);
  lines.draw(GL_LINES);
}

// The text overlay: drawn with cairo into a window-sized ARGB32 image, uploaded as a texture.
class Overlay {
 public:
  ~Overlay() {
    if (cr_) cairo_destroy(cr_);
    if (surface_) cairo_surface_destroy(surface_);
    if (texture_) glDeleteTextures(1, &texture_);
  }

  cairo_t* begin(int w, int h) {
    if (w != w_ || h != h_ || !surface_) {
      if (cr_) cairo_destroy(cr_);
      if (surface_) cairo_surface_destroy(surface_);
      surface_ = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, w, h);
      cr_ = cairo_create(surface_);
      w_ = w;
      h_ = h;
    }
    cairo_save(cr_);
    cairo_set_operator(cr_, CAIRO_OPERATOR_CLEAR);
    cairo_paint(cr_);
    cairo_restore(cr_);
    cairo_select_font_face(cr_, "DejaVu Sans Mono", CAIRO_FONT_SLANT_NORMAL,
                           CAIRO_FONT_WEIGHT_NORMAL);
    return cr_;
  }

  void upload() {
    cairo_surface_flush(surface_);
    if (!texture_) glGenTextures(1, &texture_);
    glBindTexture(GL_TEXTURE_2D, texture_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
    glPixelStorei(GL_UNPACK_ROW_LENGTH, cairo_image_surface_get_stride(surface_) / 4);
    // ARGB32 native-endian words are B, G, R, A bytes on little-endian hosts.
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, w_, h_, 0, GL_BGRA, GL_UNSIGNED_BYTE,
                 cairo_image_surface_get_data(surface_));
    glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  }

  void draw(int w, int h) const {
    if (!texture_) return;
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0, w, h, 0, -1, 1);
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // cairo's alpha is premultiplied
    glEnable(GL_TEXTURE_2D);
    glBindTexture(GL_TEXTURE_2D, texture_);
    glColor4f(1, 1, 1, 1);
    glBegin(GL_QUADS);
    glTexCoord2f(0, 0);
    glVertex2f(0, 0);
    glTexCoord2f(1, 0);
    glVertex2f(static_cast<float>(w_), 0);
    glTexCoord2f(1, 1);
    glVertex2f(static_cast<float>(w_), static_cast<float>(h_));
    glTexCoord2f(0, 1);
    glVertex2f(0, static_cast<float>(h_));
    glEnd();
    glDisable(GL_TEXTURE_2D);
    glDisable(GL_BLEND);
    (void)h;
  }

 private:
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
  GLuint texture_ = 0;
  int w_ = 0, h_ = 0;
};

void set_rgb(cairo_t* cr, Rgb c, double a = 1.0) { cairo_set_source_rgba(cr, c.r, c.g, c.b, a); }

// Lines of text on a translucent panel with its top-left corner at (x, y).
void text_panel(cairo_t* cr, double x, double y, const std::vector<std::string>& lines,
                double size) {
  cairo_set_font_size(cr, size);
  double w = 0;
  for (const auto& l : lines) {
    cairo_text_extents_t e;
    cairo_text_extents(cr, l.c_str(), &e);
    w = std::max(w, e.x_advance);
  }
  const double lh = size * 1.35;
  cairo_set_source_rgba(cr, 0, 0, 0, 0.6);
  cairo_rectangle(cr, x, y, w + 16, lh * static_cast<double>(lines.size()) + 10);
  cairo_fill(cr);
  cairo_set_source_rgba(cr, 0.92, 0.93, 0.95, 1.0);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    cairo_move_to(cr, x + 8, y + 5 + lh * static_cast<double>(i + 1) - 0.3 * size);
    cairo_show_text(cr, lines[i].c_str());
  }
}

std::string fmt(const char* f, auto... args) {
  char buf[256];
  std::snprintf(buf, sizeof buf, f, args...);
  return buf;
}

void draw_overlay(cairo_t* cr, int w, int h, const ViewerModel& m, const Options& opt,
                  int64_t now, int64_t waiting_since_ns, std::size_t drawn_bodies, DrawMode draw,
                  const std::string& frame_line) {
  const bool live = m.server_live(now);
  std::vector<std::string> lines;
  lines.push_back(fmt("kudaku-view  domain %d  %s", opt.dds.domain_id, draw_mode_name(draw)));
  if (m.has_status()) {
    const auto& s = m.status();
    lines.push_back(fmt("tick %llu  t %.3f s  gen %u  %s", static_cast<unsigned long long>(s.tick),
                        static_cast<double>(s.sim_time_ns) * 1e-9, s.generation,
                        viewer::run_state_name(s.run_state)));
    lines.push_back(fmt("step %.3f ms (max %.3f ms over 1 s)  overruns %llu",
                        static_cast<double>(s.step_compute_ns) * 1e-6,
                        static_cast<double>(m.recent_max_step_ns()) * 1e-6,
                        static_cast<unsigned long long>(s.overruns)));
  }
  for (const auto& [id, t] : m.tools()) {
    const auto& f = t.last;
    const double mag = std::sqrt(f.force[0] * f.force[0] + f.force[1] * f.force[1] +
                                 f.force[2] * f.force[2]);
    std::string flags = viewer::tool_flag_names(f.flags);
    lines.push_back(fmt("tool %u: |F| %.2f N  feedback %.0f Hz  contacts %u%s%s", id, mag,
                        t.rate_hz, f.contact_count, flags.empty() ? "" : "  ", flags.c_str()));
  }
  for (const auto& [id, b] : m.bodies()) {
    if (b.is_tool || !b.has_state) continue;
    std::size_t yielded = 0, broken = 0;
    for (uint8_t s : b.spring_state) {
      yielded += s == kudaku_SPRING_YIELDED;
      broken += s == kudaku_SPRING_BROKEN;
    }
    lines.push_back(fmt("%s: %s  %u fragment%s  yielded %zu  broken %zu", b.name.c_str(),
                        viewer::outcome_name(b.outcome), b.fragment_count,
                        b.fragment_count == 1 ? "" : "s", yielded, broken));
  }
  if (!frame_line.empty()) lines.push_back(frame_line);
  text_panel(cr, 10, 10, lines, 13);

  // Legend, bottom left.
  const double ly = h - 28;
  cairo_set_source_rgba(cr, 0, 0, 0, 0.6);
  cairo_rectangle(cr, 10, ly - 6, 860, 24);
  cairo_fill(cr);
  cairo_set_font_size(cr, 12);
  double x = 18;
  for (auto [c, label] : {std::pair{kSurfaceColour, "surface"}, std::pair{kCrackColour, "crack"},
                          std::pair{kElasticColour, "elastic"}, std::pair{kYieldedColour, "yielded"},
                          std::pair{kToolColour, "tool"}, std::pair{kForceColour, "tool force"}}) {
    set_rgb(cr, c);
    cairo_rectangle(cr, x, ly, 14, 10);
    cairo_fill(cr);
    cairo_set_source_rgba(cr, 0.9, 0.9, 0.9, 1);
    cairo_move_to(cr, x + 19, ly + 10);
    cairo_show_text(cr, label);
    x += 30 + 8.0 * static_cast<double>(std::string(label).size());
  }
  cairo_set_source_rgba(cr, 0.65, 0.65, 0.65, 1);
  cairo_move_to(cr, x + 6, ly + 10);
  cairo_show_text(cr, "drag: orbit  right: pan  wheel: zoom  f: frame  w: solid/wire/both");

  if (!live) {
    std::string title = "waiting for server";
    std::string sub;
    if (!m.topology_matched())
      sub = fmt("no kudaku-server on domain %d (for %.0f s)", opt.dds.domain_id,
                static_cast<double>(now - waiting_since_ns) * 1e-9);
    else if (!m.has_status())
      sub = "server found, no SimStatus yet";
    else
      sub = fmt("server silent for %.1f s", m.status_age_s(now));
    if (drawn_bodies > 0) sub += "  (last picture, dimmed)";
    cairo_set_font_size(cr, 30);
    cairo_text_extents_t e;
    cairo_text_extents(cr, title.c_str(), &e);
    cairo_set_font_size(cr, 14);
    cairo_text_extents_t e2;
    cairo_text_extents(cr, sub.c_str(), &e2);
    const double bw = std::max(e.x_advance, e2.x_advance) + 40;
    const double bx = (w - bw) / 2, by = h / 2.0 - 45;
    cairo_set_source_rgba(cr, 0.0, 0.0, 0.0, 0.7);
    cairo_rectangle(cr, bx, by, bw, 90);
    cairo_fill(cr);
    cairo_set_source_rgba(cr, 1.0, 0.8, 0.2, 1);
    cairo_set_font_size(cr, 30);
    cairo_move_to(cr, (w - e.x_advance) / 2, by + 42);
    cairo_show_text(cr, title.c_str());
    cairo_set_source_rgba(cr, 0.9, 0.9, 0.9, 1);
    cairo_set_font_size(cr, 14);
    cairo_move_to(cr, (w - e2.x_advance) / 2, by + 72);
    cairo_show_text(cr, sub.c_str());
  }
}

// Reads the back buffer and writes it as an opaque PNG.
bool write_screenshot(const std::string& path, int w, int h) {
  std::vector<uint8_t> px(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4);
  glFinish();
  glReadBuffer(GL_BACK);
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadPixels(0, 0, w, h, GL_BGRA, GL_UNSIGNED_BYTE, px.data());
  cairo_surface_t* s = cairo_image_surface_create(CAIRO_FORMAT_RGB24, w, h);
  uint8_t* dst = cairo_image_surface_get_data(s);
  const int stride = cairo_image_surface_get_stride(s);
  for (int y = 0; y < h; ++y)  // GL rows are bottom-up
    std::copy_n(px.data() + static_cast<std::size_t>(h - 1 - y) * static_cast<std::size_t>(w) * 4,
                static_cast<std::size_t>(w) * 4, dst + static_cast<std::size_t>(y) * stride);
  cairo_surface_mark_dirty(s);
  const bool ok = cairo_surface_write_to_png(s, path.c_str()) == CAIRO_STATUS_SUCCESS;
  cairo_surface_destroy(s);
  return ok;
}

int run(const Options& opt) {
  std::unique_ptr<client::DdsSession> session;
  try {
    session = client::open_dds(opt.dds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-view: DDS: %s\n", e.what());
    return kExitDds;
  }
  const kd::Participant& participant = *session->participant;
  // Each reader uses its topic's preset QoS (docs/protocol.md): topology reliable +
  // transient-local (a late viewer gets every body), the rest best-effort keep-last-1.
  const kd::Topic<kudaku_BodyTopology> topology_topic(participant);
  const kd::Topic<kudaku_BodyState> state_topic(participant);
  const kd::Topic<kudaku_SimStatus> status_topic(participant);
  const kd::Topic<kudaku_ToolFeedback> feedback_topic(participant);
  kd::Reader<kudaku_BodyTopology> topology_reader(topology_topic, 256);
  kd::Reader<kudaku_BodyState> state_reader(state_topic, 256);
  kd::Reader<kudaku_SimStatus> status_reader(status_topic, 4);
  kd::Reader<kudaku_ToolFeedback> feedback_reader(feedback_topic, 64);
  // BodySurface: every sample in order (changes build on each other), so a plain take.
  const kd::Topic<kudaku_BodySurface> surface_topic(participant);
  const dds_entity_t surface_reader = kd::check_entity(
      dds_create_reader(participant.handle(), surface_topic.handle(),
                        kd::preset_qos(kd::QosPreset::kSurface).get(), nullptr),
      "dds_create_reader", kudaku_TOPIC_BODY_SURFACE);
  kd::Sample<kudaku_SimStatus> status;
  std::fprintf(stderr, "kudaku-view: domain %d, %s\n", opt.dds.domain_id,
               session->config_source.c_str());

  if (!open_display()) return kExitDisplay;
  glfwSetErrorCallback([](int code, const char* what) {
    std::fprintf(stderr, "kudaku-view: GLFW error %d: %s\n", code, what);
  });
  glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
  glfwWindowHint(GLFW_DEPTH_BITS, 24);
  GLFWwindow* window = glfwCreateWindow(opt.width, opt.height, "kudaku-view", nullptr, nullptr);
  if (!window) {
    std::fprintf(stderr, "kudaku-view: cannot create an OpenGL window\n");
    glfwTerminate();
    return kExitDisplay;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(1);
  std::fprintf(stderr, "kudaku-view: OpenGL %s, %s\n",
               reinterpret_cast<const char*>(glGetString(GL_VERSION)),
               reinterpret_cast<const char*>(glGetString(GL_RENDERER)));

  Input input;
  glfwSetWindowUserPointer(window, &input);
  glfwSetMouseButtonCallback(window, on_mouse_button);
  glfwSetCursorPosCallback(window, on_cursor);
  glfwSetScrollCallback(window, on_scroll);
  glfwSetKeyCallback(window, on_key);

  int rc = kExitOk;
  std::string frames_summary;
  {
    ViewerModel model;
    Overlay overlay;
    Batch springs, masses, lines;
    SolidBatch solids;
    std::vector<uint8_t> attached;  // per mass of a body drawn solid: it has a spring
    FrameTimes frames;
    input.draw = opt.draw;
    struct SaveSummary {  // whichever way the loop ends
      FrameTimes& f;
      std::string& out;
      ~SaveSummary() { out = f.summary(); }
    } save{frames, frames_summary};
    uint64_t framed_serial = std::numeric_limits<uint64_t>::max();
    double scene_radius = 0.05;
    const int64_t start_ns = client::monotonic_ns();
    int64_t overlay_ns = 0;
    int overlay_w = 0, overlay_h = 0;
    bool was_matched = false;
    int64_t waiting_since_ns = start_ns;  // start, or when the last server went away
    constexpr int64_t kFrameNs = 16'666'667;

    while (!glfwWindowShouldClose(window) && !client::stop_requested()) {
      const int64_t frame_start = client::monotonic_ns();
      // ---- take whatever arrived (never blocks) ----
      bool matched = was_matched;
      try {
        matched = topology_reader.matched_writers() > 0;
      } catch (const std::exception&) {
      }
      if (was_matched && !matched) {
        std::fprintf(stderr, "kudaku-view: server gone; waiting for server\n");
        model.server_lost();
        waiting_since_ns = client::monotonic_ns();
      }
      if (!was_matched && matched) std::fprintf(stderr, "kudaku-view: server found\n");
      was_matched = matched;
      model.set_topology_matched(matched);
      if (topology_reader.take_latest_per_key() > 0)
        for (const auto& t : topology_reader.latest()) model.apply_topology(t);
      if (state_reader.take_latest_per_key() > 0)
        for (const auto& s : state_reader.latest()) model.apply_state(s);
      const int64_t now = client::monotonic_ns();
      if (status_reader.take_latest(*status) == 1) model.apply_status(*status, now);
      if (feedback_reader.take_latest_per_key() > 0)
        for (const auto& f : feedback_reader.latest()) model.apply_feedback(f, now);
      for (;;) {  // loans: the viewer is no real-time thread
        constexpr int kBatch = 16;
        void* buf[kBatch] = {};
        dds_sample_info_t info[kBatch];
        const dds_return_t n = dds_take(surface_reader, buf, info, kBatch, kBatch);
        if (n <= 0) break;
        for (dds_return_t i = 0; i < n; ++i)
          if (info[i].valid_data) {
            const auto& bs = *static_cast<const kudaku_BodySurface*>(buf[i]);
            const auto r = model.apply_surface(bs);
            using R = client::BodySurfaceMesh::Result;
            if ((r == R::kGap || r == R::kInvalid) && model.surface_problems() <= 10)
              std::fprintf(stderr,
                           "kudaku-view: BodySurface of body %u, generation %u, revision %u (on %u%s): "
                           "%s; waiting for a full surface\n",
                           bs.body_id, bs.generation, bs.revision, bs.base_revision,
                           bs.full ? ", full" : "", r == R::kGap ? "does not follow" : "malformed");
          }
        (void)dds_return_loan(surface_reader, buf, n);
        if (n < kBatch) break;
      }

      const bool live = model.server_live(now);
      const std::vector<const Body*> bodies = model.drawable(now);

      // ---- camera framing: until the user moves the camera (and again after f), the view
      // follows the scene, easing towards the framing of what is drawn ----
      std::array<double, 3> lo{}, hi{};
      const bool have_bounds = bounds(bodies, lo, hi);
      if (input.reframe) {
        input.user_moved = false;
        input.reframe = false;
      }
      if (have_bounds) {
        if (!opt.no_floor) lo[2] = std::min(lo[2], opt.floor_height_m);
        scene_radius = std::max(0.5 * std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) +
                                                (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                                                (hi[2] - lo[2]) * (hi[2] - lo[2])),
                                0.01);
        if (!input.user_moved) {
          OrbitCamera goal = input.camera;
          goal.frame(lo, hi);
          // A new scene is framed at once, a moving one eased towards.
          const double a = model.scene_serial() != framed_serial ? 1.0 : 0.15;
          for (int k = 0; k < 3; ++k)
            input.camera.target[k] += a * (goal.target[k] - input.camera.target[k]);
          input.camera.distance_m += a * (goal.distance_m - input.camera.distance_m);
          framed_serial = model.scene_serial();
        }
      }

      // ---- 3D ----
      int fw = 0, fh = 0;
      glfwGetFramebufferSize(window, &fw, &fh);
      fw = std::max(fw, 1);
      fh = std::max(fh, 1);
      glViewport(0, 0, fw, fh);
      glClearColor(kBackground.r, kBackground.g, kBackground.b, 1.0f);
      glClearDepth(1.0);
      glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
      glEnable(GL_DEPTH_TEST);
      glDepthFunc(GL_LEQUAL);
      glMatrixMode(GL_PROJECTION);
      glLoadMatrixd(input.camera.projection(static_cast<double>(fw) / fh).data());
      glMatrixMode(GL_MODELVIEW);
      glLoadMatrixd(input.camera.view().data());
      if (!opt.no_floor) draw_floor(input.camera, scene_radius, opt.floor_height_m, lines);

      const float dim = live ? 1.0f : 0.45f;
      springs.clear();
      masses.clear();
      lines.clear();
      solids.clear();
      const DrawMode mode = input.draw;
      const std::array<double, 3> eye = input.camera.eye();
      for (const Body* b : bodies) {
        // Solid where the body has a surface; a body without one (not sent yet, or a piece with
        // no whole cell) keeps its wire frame in every mode.
        const client::BodySurfaceMesh* surf = model.surface(*b);
        const bool solid = mode != DrawMode::kWire && surf != nullptr;
        if (solid) solids.add(*b, *surf, eye, dim);
        const bool wire = mode != DrawMode::kSolid || surf == nullptr;
        for (std::size_t i = 0; i < b->spring_a.size() && wire; ++i) {
          const uint8_t st = b->spring_state[i];
          if (st == kudaku_SPRING_BROKEN || b->spring_a[i] == b->spring_b[i]) continue;
          const Rgb c = st == kudaku_SPRING_YIELDED ? kYieldedColour
                        : b->is_tool               ? kToolColour
                                                   : kElasticColour;
          springs.add(&b->position[3 * b->spring_a[i]], c, dim);
          springs.add(&b->position[3 * b->spring_b[i]], c, dim);
        }
        // Drawn solid, a mass without springs (debris a break left) is still drawn as a point.
        if (!wire) {
          attached.assign(b->mass_count, 0);
          for (std::size_t i = 0; i < b->spring_a.size(); ++i)
            if (b->spring_state[i] != kudaku_SPRING_BROKEN) attached[b->spring_a[i]] = attached[b->spring_b[i]] = 1;
        }
        double c[3] = {0, 0, 0};
        for (std::size_t i = 0; i < b->mass_count; ++i) {
          if (wire || !attached[i])
            masses.add(&b->position[3 * i], b->is_tool ? kToolMassColour : kMassColour, dim);
          for (int k = 0; k < 3; ++k) c[k] += b->position[3 * i + static_cast<std::size_t>(k)];
        }
        // The tool's force vector from its centroid: half the scene radius per newton, capped.
        const auto t = model.tools().find(b->id);
        if (b->is_tool && live && t != model.tools().end() && b->mass_count > 0) {
          const double* f = t->second.last.force;
          const double mag = std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
          if (mag > 1e-6) {
            const double len = std::min(0.5 * scene_radius * mag, 1.5 * scene_radius);
            float p0[3], p1[3];
            for (int k = 0; k < 3; ++k) {
              p0[k] = static_cast<float>(c[k] / b->mass_count);
              p1[k] = static_cast<float>(p0[k] + len * f[k] / mag);
            }
            lines.add(p0, kForceColour, 1.0f);
            lines.add(p1, kForceColour, 1.0f);
          }
        }
      }
      solids.draw();
      glLineWidth(1.5f);
      springs.draw(GL_LINES);
      glPointSize(2.0f);
      masses.draw(GL_POINTS);
      glDisable(GL_DEPTH_TEST);  // the force vector stays visible inside the tool
      glLineWidth(3.0f);
      lines.draw(GL_LINES);
      glLineWidth(1.0f);

      // ---- overlay, redrawn at 10 Hz or on resize ----
      if (!opt.no_overlay &&
          (now - overlay_ns > 100'000'000 || fw != overlay_w || fh != overlay_h)) {
        cairo_t* cr = overlay.begin(fw, fh);
        std::string frame_line;
        if (!frames.ms.empty()) {
          const std::size_t from = frames.ms.size() > 120 ? frames.ms.size() - 120 : 0;
          double worst = 0;
          for (std::size_t i = from; i < frames.ms.size(); ++i) worst = std::max(worst, frames.ms[i]);
          frame_line = fmt("frame %.1f ms (max %.1f ms over 120)  %zu triangles", frames.ms.back(), worst,
                           solids.triangles);
        }
        draw_overlay(cr, fw, fh, model, opt, now, waiting_since_ns, bodies.size(), mode, frame_line);
        overlay.upload();
        overlay_ns = now;
        overlay_w = fw;
        overlay_h = fh;
      }
      if (!opt.no_overlay) overlay.draw(fw, fh);

      if (!opt.screenshot.empty() &&
          static_cast<double>(now - start_ns) * 1e-9 >= opt.after_s) {
        if (!write_screenshot(opt.screenshot, fw, fh)) {
          std::fprintf(stderr, "kudaku-view: cannot write %s\n", opt.screenshot.c_str());
          rc = kExitOutput;
        } else {
          std::size_t springs_drawn = springs.xyz.size() / 6;
          std::fprintf(stderr,
                       "kudaku-view: wrote %s (%dx%d): %s, %zu bodies, %zu springs drawn, "
                       "%zu triangles drawn (%s), %llu surface samples refused or out of order, "
                       "tick %llu, generation %u\n",
                       opt.screenshot.c_str(), fw, fh, live ? "server live" : "waiting for server",
                       bodies.size(), springs_drawn, solids.triangles, draw_mode_name(mode),
                       static_cast<unsigned long long>(model.surface_problems()),
                       static_cast<unsigned long long>(model.has_status() ? model.status().tick : 0),
                       model.has_status() ? model.status().generation : 0u);
        }
        break;
      }
      glFinish();  // the frame's drawing done (software GL renders here, not at the swap)
      if (frames.ms.size() < 1'000'000) frames.ms.push_back(static_cast<double>(client::monotonic_ns() - frame_start) * 1e-6);
      glfwSwapBuffers(window);
      // Pace to ~60 Hz even where swapping does not wait for a vertical blank (Xvfb), while
      // staying responsive to input.
      const int64_t left = frame_start + kFrameNs - client::monotonic_ns();
      if (left > 0)
        glfwWaitEventsTimeout(static_cast<double>(left) * 1e-9);
      else
        glfwPollEvents();
    }
  }
  glfwDestroyWindow(window);
  glfwTerminate();
  (void)dds_delete(surface_reader);
  std::fprintf(stderr, "kudaku-view: %s\n", frames_summary.c_str());
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "kudaku-view: live 3D viewer of a running kudaku-server (docs/viewer.md). Subscribes to\n"
      "kudaku/BodyTopology, BodyState, BodySurface, SimStatus and ToolFeedback and draws the\n"
      "bodies as lit solids (crack faces amber, yielded material tinted red) or as the wire frame\n"
      "(springs: elastic cyan, yielded red, broken not drawn; masses), tools and their force, the\n"
      "floor and an overlay. Left drag orbits, right drag pans, the wheel zooms, f re-frames,\n"
      "w cycles solid / wire / both, q quits.\n"
      "Exit codes: 0 done, 1 usage, 2 DDS error, 3 no display / OpenGL, 4 cannot write the PNG.",
      "kudaku-view"};
  Options opt;
  client::add_dds_options(app, opt.dds);
  auto* shot = app.add_option("--screenshot", opt.screenshot,
                              "write the framebuffer to FILE.png after --after seconds and exit");
  app.add_option("--after", opt.after_s, "seconds after start to take the --screenshot [s]")
      ->check(CLI::NonNegativeNumber)
      ->needs(shot)
      ->capture_default_str();
  app.add_option("--width", opt.width, "window width [px]")
      ->check(CLI::Range(64, 8192))
      ->capture_default_str();
  app.add_option("--height", opt.height, "window height [px]")
      ->check(CLI::Range(64, 8192))
      ->capture_default_str();
  app.add_option("--floor-height", opt.floor_height_m,
                 "height of the floor plane [m] (the protocol does not carry it; the shipped "
                 "scenes use 0)")
      ->capture_default_str();
  app.add_flag("--no-floor", opt.no_floor, "do not draw the floor");
  app.add_flag("--no-overlay", opt.no_overlay, "draw no text overlay (a clean picture)");
  const std::map<std::string, DrawMode> modes{
      {"solid", DrawMode::kSolid}, {"wire", DrawMode::kWire}, {"both", DrawMode::kBoth}};
  app.add_option("--draw", opt.draw,
                 "solid: lit surfaces (kudaku/BodySurface); wire: springs and masses; both. The "
                 "w key cycles them")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case))
      ->default_str("solid");
  app.add_option("--nice", opt.nice,
                 "lower the viewer's CPU priority by this much (0: keep it), so software OpenGL "
                 "does not compete with the server's tick")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  client::install_stop_handlers();
  // A viewer must not take CPU from the server's 1 kHz loop on a small machine (software GL
  // is CPU-bound): run at a lower scheduling priority unless told otherwise.
  if (opt.nice > 0 && ::nice(opt.nice) == -1)
    std::fprintf(stderr, "kudaku-view: cannot lower the priority (nice %d)\n", opt.nice);
  try {
    return run(opt);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-view: %s\n", e.what());
    return kExitDds;
  }
}
