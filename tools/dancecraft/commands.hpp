#pragma once
// Each subcommand registers itself on the CLI11 app; main() only dispatches.
#include <CLI/CLI.hpp>

namespace dancecraft::cli {

void add_library_commands(CLI::App& app);
void add_render_command(CLI::App& app);
void add_analyze_command(CLI::App& app);
void add_train_music_type_command(CLI::App& app);
void add_train_tempo_octave_command(CLI::App& app);
void add_listen_command(CLI::App& app);
void add_label_command(CLI::App& app);
void add_train_transition_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_dance_command(CLI::App& app);
void add_serve_command(CLI::App& app);
void add_convert_audio_command(CLI::App& app);

}  // namespace dancecraft::cli
