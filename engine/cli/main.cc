// motionstyle: the engine's tools (model info, reconstruction, evaluation, training).
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"motionstyle: zero-shot motion style transfer engine tools"};
  app.require_subcommand(1);
  motionstyle::cli::AddInfoCommand(app);
  motionstyle::cli::AddReconstructCommand(app);
  motionstyle::cli::AddEvalReconstructionCommand(app);
  motionstyle::cli::AddTrainCommand(app);
  motionstyle::cli::AddEvaluateCommand(app);
  motionstyle::cli::AddRenderCommand(app);
  motionstyle::cli::AddStylizeCommand(app);
  motionstyle::cli::AddRigCommand(app);
  motionstyle::cli::AddRetargetCommand(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
