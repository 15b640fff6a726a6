// motionstyle train: fit the autoencoder to folders of BVH files.
#include <chrono>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <sstream>

#include "cli_support.h"
#include "commands.h"
#include "motionstyle/trainer.h"

namespace motionstyle::cli {
namespace {

std::string Now() {
  const std::time_t t = std::time(nullptr);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buffer;
}

}  // namespace

void AddTrainCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("train", "Train the autoencoder on folders of BVH files");
  struct Args {
    std::vector<std::string> data;
    std::string out;
    TrainOptions options;
    double validation_fraction = 0.1;
    std::string command;
  };
  auto args = std::make_shared<Args>();
  auto& o = args->options;
  cmd->add_option("--data", args->data, "Folders of BVH files (searched recursively)")->required()->expected(1, -1);
  cmd->add_option("--out", args->out, "Model file to write")->required();
  auto* epochs = cmd->add_option("--epochs", o.epochs, "Length in epochs (windows covering the data once)");
  auto* minutes = cmd->add_option("--minutes", o.minutes, "Length in minutes of this machine's time");
  auto* steps = cmd->add_option("--steps", o.steps, "Length in optimiser steps (reproduces a --minutes run)");
  epochs->excludes(minutes)->excludes(steps);
  minutes->excludes(steps);
  cmd->add_option("--seed", o.seed, "Random seed (initialisation and sampling)")->capture_default_str();
  cmd->add_option("--learning-rate", o.learning_rate, "Peak Adam learning rate")->capture_default_str();
  cmd->add_option("--batch", o.batch_size, "Windows per step")->capture_default_str();
  cmd->add_option("--window", o.window, "Frames per window")->capture_default_str();
  cmd->add_option("--hidden", o.shape.hidden, "Hidden channels")->capture_default_str();
  cmd->add_option("--latent", o.shape.latent, "Latent channels")->capture_default_str();
  cmd->add_option("--kernel", o.shape.kernel, "Temporal kernel (odd)")->capture_default_str()->check(
      [](const std::string& s) { return std::stoi(s) % 2 == 1 ? std::string() : std::string("the kernel must be odd"); });
  cmd->add_option("--validation-fraction", args->validation_fraction, "Share of files held out by name")
      ->capture_default_str()->check(CLI::Range(0.0, 0.9));
  cmd->add_option("--checkpoint", o.checkpoint_path, "Checkpoint file, rewritten as training goes");
  cmd->add_option("--checkpoint-seconds", o.checkpoint_seconds, "Seconds between checkpoints")->capture_default_str();
  cmd->add_option("--stop-after", o.stop_after, "End this run after N steps; --resume the checkpoint later");
  cmd->add_option("--resume", o.resume_from, "Continue from this checkpoint")->check(CLI::ExistingFile);
  cmd->callback([args] {
    TrainOptions& o = args->options;
    if (o.epochs <= 0 && o.minutes <= 0 && o.steps <= 0 && o.resume_from.empty())
      Fail("give the length of training: --epochs N, --minutes M or --steps N");
    const auto start = std::chrono::steady_clock::now();
    auto data = LoadTrainingData(args->data, args->validation_fraction,
                                 [](const std::string& line) { std::cerr << line << "\n"; });
    if (!data.ok()) Fail(std::string(data.status().message()));
    std::ostringstream command;
    command << "motionstyle train";
    for (const auto& d : args->data) command << " --data " << d;
    command << " --out " << args->out << " --seed " << o.seed;
    if (o.epochs > 0) command << " --epochs " << o.epochs;
    if (o.minutes > 0) command << " --minutes " << o.minutes;
    if (o.steps > 0) command << " --steps " << o.steps;
    o.progress = &std::cerr;
    std::string folders;
    for (const auto& d : args->data) folders += (folders.empty() ? "" : " ") + d;
    o.provenance = {{"data", folders},
                    {"command", command.str()},
                    {"date", Now()},
                    {"validation_fraction", std::to_string(args->validation_fraction)},
                    {"training_files", std::to_string(data->train_files.size())},
                    {"validation_files", std::to_string(data->validation_files.size())}};
    auto result = Train(*data, o);
    if (!result.ok()) Fail(std::string(result.status().message()));
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    result->model.provenance["steps"] = std::to_string(result->steps);
    result->model.provenance["training_seconds"] = std::to_string(static_cast<long>(seconds));
    char cm[32];
    std::snprintf(cm, sizeof cm, "%.3f", result->validation_cm);
    result->model.provenance["validation_error_cm"] = cm;
    if (auto s = SaveModel(result->model, args->out); !s.ok()) Fail(std::string(s.message()));
    std::fprintf(stderr, "wrote %s: %ld steps in %.0f s, validation error %.3f cm (normalised MSE %.5f)\n",
                 args->out.c_str(), result->steps, seconds, result->validation_cm, result->validation_mse);
  });
}

}  // namespace motionstyle::cli
