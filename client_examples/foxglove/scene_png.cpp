// kudaku-scene-png: draws the derived scene channels of a recording (foxglove/bodies,
// foxglove/tools) at a moment into a PNG, from the messages alone (docs/foxglove.md,
// "Pictures"): what Foxglove's 3D panel is given, drawn by kudaku's own renderer.
#include "foxglove/scene_picture.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  CLI::App app{"kudaku-scene-png: draws a recording's derived scene channels (foxglove/bodies, "
               "foxglove/tools) at a moment into a PNG (docs/foxglove.md)"};
  std::string input, output;
  double at_s = -1;
  kudaku::render::RenderOptions o;
  o.width = 960;
  o.height = 640;
  bool no_floor = false;
  double floor_height_m = 0;
  app.add_option("recording", input, "MCAP file written by kudaku-record")->required();
  app.add_option("-o,--output", output, "PNG file to write")->required();
  app.add_option("--at", at_s, "Seconds after the recording's first message (default: the end)");
  app.add_option("--width", o.width, "Image width [px] (default 960)")
      ->check(CLI::Range(16, 8192));
  app.add_option("--height", o.height, "Image height [px] (default 640)")
      ->check(CLI::Range(16, 8192));
  app.add_option("--azimuth", o.camera.azimuth_deg, "Camera azimuth [deg] about z (default 35)");
  app.add_option("--elevation", o.camera.elevation_deg, "Camera elevation [deg] (default 25)")
      ->check(CLI::Range(-90.0, 90.0));
  app.add_option("--zoom", o.camera.zoom, "Zoom factor (default 1: everything in view)")
      ->check(CLI::Range(0.05, 50.0));
  app.add_flag("--perspective", o.camera.perspective, "Perspective instead of orthographic");
  app.add_option("--floor-height", floor_height_m,
                 "Height of the floor plane [m] (not in the messages; the shipped scenes use 0)");
  app.add_flag("--no-floor", no_floor, "Do not draw the floor");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto scene = kudaku::foxglove::scene_at(input, at_s);
    if (scene.bodies.empty() && scene.tools.empty())
      throw std::runtime_error(input + ": no foxglove/bodies or foxglove/tools entity" +
                               (at_s >= 0 ? " by " + std::to_string(at_s) + " s" : "") +
                               " (recorded with --no-scene?)");
    auto p = kudaku::foxglove::primitives(scene);
    p.floor_enabled = !no_floor;
    p.floor_height_m = floor_height_m;
    kudaku::render::write_scene_png(p, o, output);
    std::printf(
        "kudaku-scene-png: %s at %.2f s: %zu triangles, %zu segments, %zu spheres, %zu arrows -> %s\n",
        input.c_str(), scene.at_s, p.triangles.size(), p.segments.size(), p.spheres.size(),
        p.arrows.size(), output.c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-scene-png: %s\n", e.what());
    return 1;
  }
}
