// What a picture of solid bodies shows, by colour class (tests/render and tests/viewer: the same
// colours, server/render/render.hpp and the viewer's copy of them): pixels that are not the
// background, the lit crack shade (amber), the lit surface colour (steel blue), and background
// pixels enclosed by what is drawn, i.e. seen through a body that should be closed.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <vector>

namespace kudaku::test {

struct SolidLook {
  int width = 0, height = 0;
  long body = 0;     // not the background
  long crack = 0;    // amber (kCrackColour, lit): red well above blue
  long surface = 0;  // steel blue (kSurfaceColour, lit): blue at least red, not grey-dark
  long holes = 0;    // background the picture's border cannot reach over background (4-connected)
};

/// The picture's background colour, kBackground (0.08, 0.09, 0.11), within a tolerance.
inline bool is_background(int r, int g, int b) {
  return std::abs(r - 20) <= 6 && std::abs(g - 23) <= 6 && std::abs(b - 28) <= 6;
}

/// Looks at a w x h picture; `rgb(x, y)` gives a pixel as 0x..RRGGBB.
template <typename Rgb>
SolidLook look_at_solids(int w, int h, Rgb rgb) {
  SolidLook l;
  l.width = w;
  l.height = h;
  std::vector<std::uint8_t> bg(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::uint32_t px = rgb(x, y);
      const int r = (px >> 16) & 255, g = (px >> 8) & 255, b = px & 255;
      const bool back = is_background(r, g, b);
      bg[static_cast<std::size_t>(y * w + x)] = back ? 1 : 0;
      if (back) continue;
      ++l.body;
      if (r > b + 60 && g > b + 20) ++l.crack;
      if (b >= r && b > 60) ++l.surface;
    }
  std::vector<std::uint8_t> reached(bg.size(), 0);
  std::vector<int> stack;
  auto push = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    const std::size_t i = static_cast<std::size_t>(y * w + x);
    if (!bg[i] || reached[i]) return;
    reached[i] = 1;
    stack.push_back(y * w + x);
  };
  for (int x = 0; x < w; ++x) push(x, 0), push(x, h - 1);
  for (int y = 0; y < h; ++y) push(0, y), push(w - 1, y);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int x = i % w, y = i / w;
    push(x + 1, y), push(x - 1, y), push(x, y + 1), push(x, y - 1);
  }
  for (std::size_t i = 0; i < bg.size(); ++i) l.holes += bg[i] && !reached[i] ? 1 : 0;
  return l;
}

}  // namespace kudaku::test
