#include "motionstyle/stylizer.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "absl/strings/str_cat.h"
#include "motionstyle/motion_codec.h"
#include "motionstyle/stream_stylizer.h"

namespace motionstyle {

const char* StanceName(Stance stance) {
  switch (stance) {
    case Stance::kStepping: return "stepping";
    case Stance::kStanding: return "standing";
    case Stance::kAny: break;
  }
  return "any";
}

absl::StatusOr<Stance> ParseStance(const std::string& name) {
  for (Stance s : {Stance::kAny, Stance::kStepping, Stance::kStanding})
    if (name == StanceName(s)) return s;
  return absl::InvalidArgumentError(absl::StrCat("stance must be any, stepping or standing, got \"", name, "\""));
}

absl::Status CheckStylizeRequest(const Model& model, const std::vector<WeightedStyle>& styles,
                                 const StylizeOptions& options) {
  auto invalid = [](auto&&... parts) { return absl::InvalidArgumentError(absl::StrCat(parts...)); };
  if (styles.empty()) return invalid("no style given");
  if (options.elastic && !(options.stretch_range > 0 && options.stretch_range < 1))
    return invalid("stretch range must be in (0, 1), got ", options.stretch_range);
  if (options.elastic && !(options.stretch_step_seconds > 0))
    return invalid("stretch step must be positive, got ", options.stretch_step_seconds, " s");
  if (!(options.tempo_weight >= 0)) return invalid("tempo weight must be >= 0, got ", options.tempo_weight);
  if (options.keep_content && !(options.content_window_seconds > 0))
    return invalid("content window must be positive, got ", options.content_window_seconds, " s");
  if (options.keep_content && !(options.turn_content_window_seconds > 0))
    return invalid("turn content window must be positive, got ", options.turn_content_window_seconds, " s");
  if (options.keep_gestures && !(options.gesture_near >= 0 && options.gesture_far > options.gesture_near))
    return invalid("gesture distances must be 0 <= near < far arm lengths, got near ", options.gesture_near, ", far ",
                   options.gesture_far);
  if (!(options.smoothing_frames >= 0 && options.smoothing_frames <= 10))
    return invalid("smoothing must be in [0, 10] frames, got ", options.smoothing_frames);
  if (std::string e = options.strength.Check(); !e.empty()) return invalid("strength: ", e);
  if (options.strength.Min() < 0 || options.strength.Max() > 1)
    return invalid("strength must stay in [0, 1], got values from ", options.strength.Min(), " to ",
                   options.strength.Max());
  for (std::size_t i = 0; i < styles.size(); ++i) {
    const WeightedStyle& s = styles[i];
    if (s.bank == nullptr) return invalid("style ", i, " has no bank");
    if (s.bank->model_id != model.id)
      return invalid("style ", i, " was prepared with model ", s.bank->model_id, ", not this model (", model.id, ")");
    if (s.bank->patch_frames < MinimumPatchFrames(model))
      return invalid("style ", i, ": patch of ", s.bank->patch_frames, " frames is shorter than the minimum ",
                     MinimumPatchFrames(model));
    if (std::string e = s.weight.Check(); !e.empty()) return invalid("style ", i, " weight: ", e);
    if (s.weight.Min() < 0) return invalid("style ", i, " has a negative weight (", s.weight.Min(), ")");
    if (!s.mask.joint_weight.empty() &&
        static_cast<int>(s.mask.joint_weight.size()) != model.layout.skeleton.num_joints())
      return invalid("style ", i, ": its body mask has ", s.mask.joint_weight.size(), " joints, the model's skeleton ",
                     model.layout.skeleton.num_joints());
  }
  return absl::OkStatus();
}

namespace {

// Linear lookup of a per-frame value at a fractional frame, clamped at both ends.
double ValueAt(const std::vector<double>& values, double at) {
  const int last = static_cast<int>(values.size()) - 1;
  if (at <= 0 || last == 0) return values.front();
  if (at >= last) return values.back();
  const int i = static_cast<int>(at);
  return values[i] + (at - i) * (values[i + 1] - values[i]);
}

}  // namespace

absl::StatusOr<StylizedClip> Stylize(const Model& model, const Clip& source, const std::vector<WeightedStyle>& styles,
                                     const StylizeOptions& options) {
  if (auto s = CheckStylizeRequest(model, styles, options); !s.ok()) return s;
  if (source.num_frames == 0) return absl::InvalidArgumentError("source has no frames");
  const double fps = model.layout.frame_rate;
  std::optional<Clip> resampled;
  if (!SameFrameRate(source.frame_rate, fps)) resampled = Resample(source, fps);
  const Clip& clip = resampled ? *resampled : source;

  // The converter's core over the whole clip (stream_stylizer.h). The feet are cleaned below,
  // on the user's proportions.
  StreamOptions core;
  static_cast<ConverterOptions&>(core) = options;
  core.whole_clip = true;
  core.clean_up_feet = false;
  auto converter = StreamStylizer::Create(model, styles, options.strength, core);
  if (!converter.ok()) return converter.status();
  std::vector<StreamFrame> frames;
  if (auto s = (*converter)->Push(clip, &frames); !s.ok())
    return absl::InvalidArgumentError(absl::StrCat("source: ", s.message()));
  (*converter)->Finish(&frames);

  const int T = static_cast<int>(frames.size());
  Clip out = RestClip(model.layout.skeleton, T, fps);
  std::vector<double> source_time(T), strength(T);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < out.num_joints(); ++j) {
      out.rotation(t, j) = frames[t].rotations[j];
      out.translation(t, j) = frames[t].translations[j];
    }
    source_time[t] = frames[t].source_time;
    strength[t] = frames[t].strength;
  }
  StylizedClip result;
  result.clip = ClipLike(model, out, source);
  result.mean_stretch = clip.num_frames > 1 ? (T - 1.0) / (clip.num_frames - 1.0) : 1.0;
  const double to_model_frames = fps / source.frame_rate;
  std::vector<double> output_strength;
  for (int j = 0; j < result.clip.num_frames; ++j) {
    result.source_time.push_back(ValueAt(source_time, j * to_model_frames));
    output_strength.push_back(ValueAt(strength, j * to_model_frames));
  }
  if (options.clean_up_feet) result.clip = CleanUpFootContacts(model.layout, result.clip, options.feet, output_strength);
  return result;
}

}  // namespace motionstyle
