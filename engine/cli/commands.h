// The `motionstyle` command line: one function per subcommand, each adding itself to the app.
#pragma once

#include <CLI/CLI.hpp>

namespace motionstyle::cli {

void AddInfoCommand(CLI::App& app);
void AddReconstructCommand(CLI::App& app);
void AddEvalReconstructionCommand(CLI::App& app);
void AddTrainCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddStylizeCommand(CLI::App& app);
void AddRigCommand(CLI::App& app);
void AddRetargetCommand(CLI::App& app);

}  // namespace motionstyle::cli
