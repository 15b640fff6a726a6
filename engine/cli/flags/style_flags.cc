#include "style_flags.h"

#include "absl/strings/str_cat.h"

namespace motionstyle::cli {

void AddStanceOption(CLI::App* cmd, std::vector<std::string>* stances) {
  cmd->add_option("--stance", *stances,
                  "Which source frames each --style is for, in order: any (default), stepping or standing. A "
                  "style's walk as stepping beside a standing take of it as standing: where the source stands, "
                  "the take's posture on the source's own planted legs and the take's upper body; where it "
                  "steps, the walk (e.g. --style walk.bvh --stance stepping --style stand.bvh --stance standing)")
      ->check(CLI::IsMember({StanceName(Stance::kAny), StanceName(Stance::kStepping), StanceName(Stance::kStanding)}));
}

absl::Status CheckOnePerStyle(const std::string& flag, std::size_t given, std::size_t styles) {
  if (given == 0 || given == styles) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat(flag, ": expected ", styles, " (one per --style, in order), got ", given));
}

absl::StatusOr<std::vector<Stance>> ParseStances(const std::vector<std::string>& names, std::size_t styles) {
  if (absl::Status s = CheckOnePerStyle("--stance", names.size(), styles); !s.ok()) return s;
  std::vector<Stance> out(styles, Stance::kAny);
  for (std::size_t i = 0; i < names.size(); ++i) {
    auto stance = ParseStance(names[i]);
    if (!stance.ok()) return absl::InvalidArgumentError(absl::StrCat("--stance: ", stance.status().message()));
    out[i] = *stance;
  }
  return out;
}

}  // namespace motionstyle::cli
