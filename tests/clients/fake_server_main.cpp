// kudaku_fake_server: the test stand-in for kudaku-server as a program, for trying kudaku-tool
// by hand before the real server exists (virtual wall at z = 0, k = 500 N/m by default).
//
//   kudaku_fake_server [--domain ID] [--dds-config FILE] [--stiffness N_PER_M] [--wall-z M]
#include "fake_server.hpp"

#include "kudaku_client/dds_options.hpp"
#include "kudaku_client/signals.hpp"

#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <thread>

int main(int argc, char** argv) {
  using namespace kudaku::client;
  CLI::App app{"kudaku_fake_server: answers ToolCommands with a virtual-wall ToolFeedback at 1 kHz "
               "(a test stand-in for kudaku-server; stops on Ctrl-C)", "kudaku_fake_server"};
  DdsOptions dds_opt;
  test::FakeServerOptions opt;
  add_dds_options(app, dds_opt);
  app.add_option("--stiffness", opt.stiffness, "wall stiffness [N/m]")->capture_default_str();
  app.add_option("--wall-z", opt.wall_z, "wall height [m]; force +z below it")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  install_stop_handlers();
  try {
    auto session = open_dds(dds_opt);
    test::FakeServer server(*session->participant, opt);
    std::fprintf(stderr, "kudaku_fake_server: domain %d, %s; Ctrl-C stops\n", dds_opt.domain_id,
                 session->config_source.c_str());
    while (!stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::fprintf(stderr, "kudaku_fake_server: %llu ticks, %llu feedback samples\n",
                 static_cast<unsigned long long>(server.ticks()),
                 static_cast<unsigned long long>(server.feedback_written()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku_fake_server: %s\n", e.what());
    return 2;
  }
  return 0;
}
