// msdm: how visible is a change to a 3D mesh? (MSDM, MSDM2 and baselines)
#include "commands.h"

#include <CLI/CLI.hpp>

#include <iostream>
#include <vector>

int main(int argc, char** argv) {
  using namespace msdm::tool;
  CLI::App app{"msdm: perceptual distortion metrics (MSDM, MSDM2) for triangle meshes"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "msdm 0.1.0");
  auto compare = add_compare(app);
  auto simplify = add_simplify(app);
  auto distort = add_distort(app);
  auto calibrate = add_calibrate(app);
  auto quantize = add_quantize(app);
  auto watermark = add_watermark(app);
  // CLI11 reports a mistyped command as "A subcommand is required": name it
  // (at each level: msdm watermark embed).
  {
    CLI::App* level = &app;
    std::string path = "";
    for (int i = 1; i < argc && argv[i][0] != '-'; ++i) {
      const auto subs = level->get_subcommands([](CLI::App*) { return true; });
      if (subs.empty()) break;
      CLI::App* next = nullptr;
      std::string names;
      for (CLI::App* c : subs) {
        names += (names.empty() ? "" : ", ") + c->get_name();
        if (c->get_name() == argv[i]) next = c;
      }
      if (!next) {
        std::cerr << "msdm: usage: unknown command '" << path << one_line(argv[i]) << "' (" << path
                  << "commands: " << names << ")\n";
        return 2;
      }
      path += next->get_name() + " ";
      level = next;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0 (CLI11 prints them); every other parse
    // error is a usage error (2), on one line like the tool's own.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::string command = "msdm";
    for (const CLI::App* level = &app;;) {
      const auto chosen = level->get_subcommands();
      if (chosen.empty()) break;
      level = chosen.front();
      command += " " + level->get_name();
    }
    std::cerr << "msdm: usage: " << one_line(e.what()) << " (" << command << " --help lists the options)\n";
    return 2;
  }
  try {
    if (app.got_subcommand("compare")) return compare();
    if (app.got_subcommand("simplify")) return simplify();
    if (app.got_subcommand("distort")) return distort();
    if (app.got_subcommand("calibrate")) return calibrate();
    if (app.got_subcommand("quantize")) return quantize();
    if (app.got_subcommand("watermark")) return watermark();
    return 2;
  } catch (const UsageError& e) {
    std::cerr << "msdm: usage: " << one_line(e.what()) << "\n";
    return 2;
  } catch (const msdm::Error& e) {
    std::cerr << "msdm: error: " << one_line(e.what()) << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "msdm: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "msdm: error: " << one_line(e.what()) << "\n";
    return 1;
  }
}
