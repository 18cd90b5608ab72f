// dancecraft: one command-line tool, one subcommand per job.
#include <iostream>

#include "commands.hpp"
#include "dancecraft/core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"DanceCraft: an avatar that improvises a dance to the music it hears"};
  app.require_subcommand(1);
  dancecraft::cli::add_library_commands(app);
  dancecraft::cli::add_render_command(app);
  dancecraft::cli::add_analyze_command(app);
  dancecraft::cli::add_train_music_type_command(app);
  dancecraft::cli::add_train_tempo_octave_command(app);
  dancecraft::cli::add_listen_command(app);
  dancecraft::cli::add_label_command(app);
  dancecraft::cli::add_train_transition_command(app);
  dancecraft::cli::add_bench_command(app);
  dancecraft::cli::add_dance_command(app);
  dancecraft::cli::add_serve_command(app);
  dancecraft::cli::add_convert_audio_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const dancecraft::Error& e) {
    std::cerr << "dancecraft: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
