#include "motionstyle/stream_stylizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <optional>

#include "absl/strings/str_cat.h"
#include "frame_window.h"
#include "motionstyle/arm_reach.h"
#include "motionstyle/elastic_patch_matcher.h"
#include "motionstyle/features.h"
#include "motionstyle/foot_contact_cleanup.h"
#include "motionstyle/gait.h"
#include "motionstyle/latent_statistics.h"
#include "motionstyle/mirror.h"
#include "motionstyle/model_rig.h"
#include "motionstyle/motion_codec.h"

namespace motionstyle {
namespace {

// A body mask per pose channel (three per rotating joint).
Eigen::RowVectorXf ChannelMask(const FeatureLayout& layout, const BodyMask& mask) {
  Eigen::RowVectorXf out(layout.pose_dim());
  for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i)
    out.segment<3>(3 * i).setConstant(mask.at(layout.rotating_joints[i]));
  return out;
}

// Reaches in low-latency mode: the encoder and decoder see this many future frames.
constexpr int kLowLatencyReach = 2;
constexpr int kLowLatencyPatch = 8;
// How much recent source motion the stream keeps for its cadence estimate (and how much it
// needs before the tempo prior starts).
constexpr double kCadenceWindowSeconds = 4.0;
constexpr double kCadenceMinimumSeconds = 2.0;
// The mirrored stream's mean is refreshed from blocks of this many frames (every 4th encoded).
constexpr int kMirrorBlock = 32;
constexpr int kMirrorStride = 4;
constexpr long kSymmetricDelay = 64;
constexpr double kSymmetricPriorFrames = 30;
constexpr double kStatisticsRefresh = 0.05;
// The content window follows a turn (ConverterOptions::turn_content_window_seconds): the
// heading read over half a second, rates in rad/s.
constexpr double kTurnReachSeconds = 0.5;
constexpr double kTurnRateFrom = 0.2, kTurnRateFull = 0.5;
// The gesture term holds an arm's weight this many frames after its hand came back near the
// style's hands.
constexpr long kGestureHold = 15;

double Lerp(double a, double b, double t) { return a + (b - a) * t; }

// Rows past a patch's start that its longest candidate window samples.
int WindowReach(int longest, int L) { return static_cast<int>(std::ceil((L - 1.0) * longest / L - 1e-9)); }

// The smoothing filter's reach in a stream: one standard deviation (offline takes three),
// since every frame of reach is a frame of lookahead; none in low-latency mode.
int SmoothingReach(const StreamOptions& o) {
  if (o.low_latency || o.smoothing_frames <= 0) return 0;
  return static_cast<int>(std::ceil((o.whole_clip ? 3 : 1) * o.smoothing_frames));
}

// The foot clean-up's options: low latency smooths no correction (it would wait for it).
FootCleanupOptions FeetOptions(const StreamOptions& o) {
  FootCleanupOptions feet = o.feet;
  if (o.low_latency) feet.smoothing_frames = 0;
  return feet;
}

// Output frames the foot clean-up holds each frame for (foot_contact_cleanup.h FootCleaner).
int FootLookahead(const StreamOptions& o) {
  const int least = FootCleaner::MinLookahead(FeetOptions(o));
  return o.low_latency ? least : std::max(least, o.foot_lookahead_frames);
}

std::vector<int> TrackLengths(const StreamOptions& o, int L, double fps) {
  if (!o.elastic) return {L};
  if (o.low_latency) return CandidateLengths(L, 0.25, 2);
  return ConverterLengths(L, true, o.stretch_range, o.stretch_step_seconds, fps);
}


// One style's patch plan and output on its own time base (output frames of this style).
struct Track {
  const StyleBank* bank = nullptr;
  std::vector<int> lengths;
  // Decided patches (absolute index k from patches.begin()) and their seams (seam k joins
  // patch k and k + 1).
  Window<PatchChoice> patches;
  Window<PatchChoice> seams;
  long origin = 0;           // source frame where the track's first patch starts
  long next_start = 0;       // source frame where the next patch starts
  double target_end = 0;     // tempo prior's accumulated target (source frames)
  bool complete = false;     // the source ended and every patch is decided
  // Final output frames of this track: coloured latent (slow part replaced by the style's
  // mean when the content term is on), root height, source frame shown.
  Window<Eigen::RowVectorXf> latent;
  Window<double> height;
  Window<double> speed;      // the style frames' speed over ground (RootMode::kStyleStride)
  Window<double> standing;   // how much the style frames stand (StyleBank::standing)
  Window<double> source_frame;
  // Each source frame's gesture weight of each arm against this style's clip (arm_reach.h),
  // by source frame (ReadGestures).
  Window<std::array<float, 2>> gesture_raw;
  long final_end = 0;        // output frames [0, final_end) are final
  // Trailing sum over the last `content_window` coloured rows (for the slow part).
  Window<Eigen::RowVectorXf> coloured;
  Eigen::RowVectorXf coloured_sum;
  long inverse_cursor = 0;   // output frame the inverse time map has reached
  bool content_centred = false;  // a whole clip's: CentreContent has run
  // Body mask per pose channel (1 everywhere without one), and its share of the gait: how
  // much of the timing, height and stride the style decides (the legs' mean weight). A live
  // change (SetMasks) ramps from the `from` values to these over `change` (0 to 1, source
  // seconds).
  Eigen::RowVectorXf channel_mask, channel_mask_from;
  double gait = 1, gait_from = 1;
  Curve change = Curve::Constant(1);
  Eigen::RowVectorXf MaskAt(double seconds) const {
    const float c = static_cast<float>(change.At(seconds));
    return c == 1 ? channel_mask : (channel_mask_from + c * (channel_mask - channel_mask_from)).eval();
  }
  double GaitAt(double seconds) const {
    const double c = change.At(seconds);
    return gait_from + c * (gait - gait_from);
  }
  std::unique_ptr<PatchSearch> search;  // a whole clip's: over State::whitened
};

// The autoencoder's weights laid out for windows (autoencoder.h), prepared once per model
// (2 MB) and shared by every stream of it. A model with an id (its file's checksum, which
// names its exact weights) keeps its layout while the process runs, so that offline calls,
// each with a short-lived converter, do not lay the weights out again (3 % of a 300-frame
// Stylize); a model without one keeps it while a stream of it lives.
std::shared_ptr<const WindowKernels> SharedWindowKernels(const Model& model) {
  // Never destroyed: a server's threads may open a stream while the process exits.
  static std::mutex& mutex = *new std::mutex;
  static auto& by_id = *new std::map<std::string, std::shared_ptr<const WindowKernels>>;
  static auto& by_address = *new std::map<const Model*, std::weak_ptr<const WindowKernels>>;
  std::lock_guard<std::mutex> lock(mutex);
  if (!model.id.empty()) {
    std::shared_ptr<const WindowKernels>& kernels = by_id[model.id];
    if (!kernels) kernels = std::make_shared<const WindowKernels>(model.weights);
    return kernels;
  }
  if (auto existing = by_address[&model].lock()) return existing;
  auto kernels = std::make_shared<const WindowKernels>(model.weights);
  by_address[&model] = kernels;
  return kernels;
}

}  // namespace

struct StreamStylizer::State {
  const Model* model = nullptr;
  const FeatureLayout* layout = nullptr;
  StreamOptions options;
  std::shared_ptr<const WindowKernels> kernels;
  Mirror mirror;
  int encoder_reach = 7, decoder_reach = 7, smoothing_reach = 3;
  int content_window = 30, turn_content_window = 30, turn_reach = 15;
  double max_warp_frames = 60;
  double fps = 30;

  // Source side, by source frame.
  FootJoints gait_feet;              // the layout's feet (gait.h FindFeet)
  std::vector<double> foot_lead;     // the cadence signal (gait.h FootLead) of the last seconds of source
  Window<Eigen::RowVectorXf> pose;   // features
  Window<Eigen::RowVectorXf> mirrored_pose;
  Window<double> x, z, heading, height;
  Window<double> distance;           // travelled along the root's path on the ground
  // The gesture term (keep_gestures): the arms' chains, each source frame's hands, and how
  // much of a gesture each arm makes at each source frame against the styles (each style's,
  // Track::gesture_raw, held over the gesture and mixed by the blend weights as the mixer
  // reaches the frame, ReadGestures).
  std::optional<ArmChains> arms;
  Window<ArmReachRow> reach;
  Window<std::array<float, 2>> gesture;
  // How much each source frame stands (gait.h), read when the standing term or a style's
  // stance needs it (read_standing); for the standing term (keep_standing), the channels it
  // keeps (the pelvis and the legs), and the rotating rows of the pelvis and of the spine
  // joint that hangs from it (whose rotation makes up for the pelvis's).
  bool read_standing = false;
  Window<float> standing;
  // With a standing take (a kStanding style), the source's standing posture so far, by source
  // frame: prefix sums of its pose (normalised) weighted by how much each frame stands, and of
  // those weights (SourceStandingPose).
  Window<Eigen::RowVectorXd> standing_pose_sum;
  Window<double> standing_weight_sum;
  Eigen::RowVectorXf standing_channels;
  int standing_pelvis = -1, standing_spine = -1;
  // The model's mean posture (its normalisation's mean pose): a style's stance is its
  // StyleBank::mean_pose less this.
  Eigen::RowVectorXf model_mean_pose;
  Window<Eigen::RowVectorXf> latent;
  Eigen::RowVectorXf previous_pose;  // exp-maps of the last frame, for continuity
  Eigen::RowVectorXf previous_mirrored_pose;
  double previous_heading = 0;
  bool finished = false;

  // Source statistics: prior moments plus running sums.
  Eigen::RowVectorXd prior_mean;
  Eigen::MatrixXd prior_second;      // E[z z^T] of the prior
  Eigen::RowVectorXd sum;
  Eigen::MatrixXd sum_outer;
  long counted = 0;
  // The source's statistics when known: from Create (known_source) or, for a whole clip, read
  // at Finish; then no prior and no running estimate.
  std::optional<SourceStatistics> known;
  RowMatrixXf whitened;              // a whole clip's latents, whitened once with `known`
  LatentStatistics statistics;
  long statistics_at = -1;           // `counted` when statistics were last decomposed
  // Prefix sums of the mirrored stream's latents at every kMirrorStride-th frame (entry i is
  // the sum over frames 0, stride, ..., i * stride), for the symmetric mean.
  Window<Eigen::RowVectorXd> mirror_prefix;
  // Prior of the symmetric mean: a registered source's own (clip and mirror), counted as
  // prior_frames frames, else the first style's, counted as kSymmetricPriorFrames.
  Eigen::RowVectorXf symmetric_prior;
  double symmetric_prior_frames = 0;
  long mirror_next = 0;
  Window<Eigen::RowVectorXf> latent_trailing_sum;  // prefix sums for the trailing average

  std::vector<std::unique_ptr<StyleBank>> owned_banks;  // low latency: banks re-cut to 8 frames
  std::vector<Track> tracks;
  std::vector<Curve> weights;        // over source seconds
  std::vector<Stance> stances;       // each style's (WeightedStyle::stance)
  bool gated = false;                // a style's stance is not kAny: its weight reads the standing
  bool standing_take = false;        // a style is kStanding: the source's standing posture is kept
  Curve strength;

  // Mixer, by source frame: the output frame that shows it, and each track's own.
  Window<double> output_at;
  std::vector<Window<double>> track_at;
  long mixed_end = 0;                // mixed output frames [0, mixed_end) exist
  // Latent rows to decode, one per output frame, with the DecoderHiddenRows of each (computed
  // once): the mix alone; with body masks one layer per track (its own mix with the source),
  // decoded apart and combined per joint with the source's reconstruction.
  struct Layer {
    Window<Eigen::RowVectorXf> mixed, decoder_rows;
  };
  std::vector<Layer> layers;
  bool masked = false;
  // With masks: the source's reconstruction at its own rate (decoded over its own latents,
  // not over the time-warped rows of an output layer), by source frame, for the joints
  // outside every mask at each output frame's source time.
  Window<Eigen::RowVectorXf> source_hidden, source_decoded;
  // Per output frame: source frame, root height, the styles' strength on the gait (the
  // strength, times the legs' share with masks, less a gesture's hold: the stride's weight),
  // on the legs (the same but for the gesture: the foot clean-up's weight), the styles'
  // speed over ground, and the standing term's weight (how much the source stands where the
  // style frames used step: KeepStanding).
  Window<double> mixed_source, mixed_height, mixed_strength, mixed_legs, mixed_speed, mixed_standing;
  // With masks, per decoded row: the strength times each channel's share of style (the
  // smoothing's weight, so joints outside every mask stay the source's reconstruction).
  Window<Eigen::RowVectorXf> decoded_share;
  Window<Eigen::RowVectorXf> decoded;  // decoded (normalised back) pose rows
  long emitted = 0;                  // output frames made (into the foot clean-up, if on)
  // RootMode::kStyleStride: distance travelled so far, and the source frame it has reached.
  double travelled = 0;
  long distance_cursor = 0;
  long frames_in = 0;

  // Output side: the foot clean-up holds made frames for its lookahead; their source times
  // wait beside them (one out per frame in, in order).
  std::unique_ptr<FootCleaner> feet;
  std::deque<double> held_source_time;
  std::vector<FramePose> cleaned;    // scratch
  std::vector<Quat> local_rotations;  // scratch: a made frame's joints from their exp maps
  long handed_out = 0;

  int ell_max() const {
    int m = 0;
    for (const Track& t : tracks) m = std::max(m, t.lengths.back());
    return m;
  }
};

namespace {

using State = StreamStylizer::State;

// Appends source frames: features (exp-maps continuous with the previous frame), the root
// path and height.
absl::Status AppendFrames(State& s, const Clip& frames) {
  const FeatureLayout& layout = *s.layout;
  if (std::string m = DescribeSkeletonMismatch(layout, frames.skeleton); !m.empty())
    return absl::InvalidArgumentError(absl::StrCat("skeleton differs from the model's: ", m));
  if (!SameFrameRate(frames.frame_rate, s.fps))
    return absl::InvalidArgumentError(absl::StrCat("frame rate: expected ", s.fps, " frames/s, got ", frames.frame_rate));
  for (const Quat& q : frames.rotations)
    if (!q.coeffs().allFinite()) return absl::InvalidArgumentError("a rotation is not finite");
  for (const Vec3& v : frames.translations)
    if (!v.allFinite()) return absl::InvalidArgumentError("a translation is not finite");

  auto features = ToFeatures(layout, frames, s.previous_pose);
  if (!features.ok()) return features.status();
  // The mirror serves the content term's symmetric mean only.
  absl::StatusOr<Features> mirrored = Features();
  if (s.options.keep_content) mirrored = ToFeatures(layout, MirrorClip(s.mirror, layout, frames), s.previous_mirrored_pose);
  if (!mirrored.ok()) return mirrored.status();
  // Nothing fails past here: the stream changes only now.
  const int last = frames.num_frames - 1;
  s.previous_pose = features->pose.row(last);
  // Stored normalised: the encoder's zero padding is zero in normalised units.
  const RowMatrixXf pose = s.model->normalisation.Apply(features->pose);
  if (s.arms)
    for (int f = 0; f < frames.num_frames; ++f) s.reach.push_back(ArmReach(layout, *s.arms, features->pose.row(f)));
  if (s.options.keep_content) {
    s.previous_mirrored_pose = mirrored->pose.row(last);
    const RowMatrixXf mirrored_pose = s.model->normalisation.Apply(mirrored->pose);
    for (int f = 0; f < frames.num_frames; ++f) s.mirrored_pose.push_back(mirrored_pose.row(f));
  }
  const Clip folded = FoldTrajectoryAncestors(layout, frames);
  const Vec3 offset = TrajectoryAncestorsOffset(layout);
  const int t = layout.trajectory_joint;
  for (int f = 0; f < frames.num_frames; ++f) {
    s.pose.push_back(pose.row(f));
    const Vec3 p = offset + folded.translation(f, t);
    double h = HeadingOf(layout, folded.rotation(f, t));
    if (s.frames_in + f > 0) h = s.previous_heading + std::remainder(h - s.previous_heading, 2 * M_PI);
    s.previous_heading = h;
    const long i = s.frames_in + f;
    s.distance.push_back(i == 0 ? 0.0 : s.distance[i - 1] + std::hypot(p.x() - s.x[i - 1], p.z() - s.z[i - 1]));
    s.x.push_back(p.x());
    s.z.push_back(p.z());
    s.height.push_back(p.dot(kUp));
    s.heading.push_back(h);
  }
  // Keep the last few seconds of the cadence signal, read once per frame: appended to, and
  // cut back to those seconds only when it holds twice as many, so a frame costs O(1).
  const std::vector<double> lead = FootLead(layout, s.gait_feet, frames);
  s.foot_lead.insert(s.foot_lead.end(), lead.begin(), lead.end());
  const std::size_t keep = static_cast<std::size_t>(kCadenceWindowSeconds * s.fps);
  if (!s.options.whole_clip && s.foot_lead.size() > 2 * keep)
    s.foot_lead.erase(s.foot_lead.begin(), s.foot_lead.end() - static_cast<long>(keep));
  s.frames_in += frames.num_frames;
  return absl::OkStatus();
}

// Rows [from, to) of a window of row vectors as a matrix (rows outside it are zero).
RowMatrixXf Rows(const Window<Eigen::RowVectorXf>& w, long from, long to, int width) {
  RowMatrixXf out = RowMatrixXf::Zero(std::max(0L, to - from), width);
  const long a = std::max(from, w.begin()), b = std::min(to, w.end());
  if (a < b) w.CopyRows(a, b, out, a - from);
  return out;
}

void AdvanceTrack(State& s, Track& track);
void EncodeMirrorMeans(State& s);

// Rows [from, to) of a window of rows that exist (from >= its first row), and past its last
// row up to `to`, the last row repeated when `repeat_last` (a low-latency stream's guess at
// frames it does not have yet).
RowMatrixXf Context(const Window<Eigen::RowVectorXf>& w, long from, long to, bool repeat_last) {
  const long real_end = std::min(to, w.end());
  const long end = repeat_last ? to : real_end;
  RowMatrixXf out(std::max(0L, end - from), w.width());
  if (from < real_end) w.CopyRows(from, real_end, out, 0);
  for (long i = std::max(from, real_end); i < end; ++i) out.row(i - from) = w[w.end() - 1];
  return out;
}

// Latents the next patch decision of any track needs (AdvanceTrack's condition).
long NextDecisionLatents(const State& s) {
  long need = std::numeric_limits<long>::max();
  for (const Track& t : s.tracks)
    if (!t.complete) need = std::min(need, t.next_start + WindowReach(t.lengths.back(), t.bank->patch_frames) + 1);
  return need;
}

// Encodes every source frame whose encoder window is complete (or every frame once the
// source ended), and updates the running statistics and trailing sums.
//
// Only patch decisions read new latents (everything after them reads what a decision
// covered), so when every frame's context is real (not low-latency mode) the frames wait
// until a decision can be made and are encoded then in one product: encoding a frame as it
// arrives reads the whole encoder (1 MB) for one row. The latents and the order of the
// per-latent steps below are the same either way.
void EncodeAvailable(State& s) {
  const long ready = s.finished ? s.pose.end() : s.pose.end() - s.encoder_reach;
  const long first = s.latent.end();
  const int pad = s.model->weights.kernel / 2;
  const bool guesses = !s.finished && s.encoder_reach < pad;
  if (ready <= first || (!s.finished && !guesses && ready < NextDecisionLatents(s))) {
    EncodeMirrorMeans(s);
    return;
  }
  // Frames before the stream's start and after its end are zero (normalised), as offline;
  // frames not arrived yet are the newest repeated (low latency only).
  const long from = std::max(0L, first - pad);
  const RowMatrixXf context = Context(s.pose, from, ready + pad, guesses);
  const RowMatrixXf z = EncodeWindow(*s.kernels, context, static_cast<int>(first - from), static_cast<int>(ready - first));
  // One latent at a time, each track deciding what it can after each: every decision sees
  // exactly the frames it needs, however the source was split into messages.
  for (int r = 0; r < z.rows(); ++r) {
    const Eigen::RowVectorXd zd = z.row(r).cast<double>();
    s.sum += zd;
    s.sum_outer.noalias() += zd.transpose() * zd;
    ++s.counted;
    s.latent.push_back(z.row(r));
    if (s.latent_trailing_sum.size())
      s.latent_trailing_sum.push_back(s.latent_trailing_sum[s.latent_trailing_sum.end() - 1] + z.row(r));
    else
      s.latent_trailing_sum.push_back(Eigen::RowVectorXf::Zero(z.cols()) + z.row(r));
    for (Track& t : s.tracks) AdvanceTrack(s, t);
  }
  EncodeMirrorMeans(s);
}

// The mirrored stream's mean, from blocks whose frames all have their encoder context.
void EncodeMirrorMeans(State& s) {
  const int pad = s.model->weights.kernel / 2;
  while (s.mirror_next + kMirrorBlock + pad <= s.mirrored_pose.end() ||
         (s.finished && s.mirror_next < s.mirrored_pose.end())) {
    const long block_end = std::min(s.mirror_next + kMirrorBlock, s.mirrored_pose.end());
    const long block_from = std::max(0L, s.mirror_next - pad);
    const RowMatrixXf m = Context(s.mirrored_pose, block_from, block_end + pad, false);
    const int count = static_cast<int>((block_end - s.mirror_next + kMirrorStride - 1) / kMirrorStride);
    const RowMatrixXf z =
        EncodeWindow(*s.kernels, m, static_cast<int>(s.mirror_next - block_from), count, kMirrorStride);
    for (int r = 0; r < count; ++r) {
      if (s.mirror_prefix.size())
        s.mirror_prefix.push_back(s.mirror_prefix[s.mirror_prefix.end() - 1] + z.row(r).cast<double>());
      else
        s.mirror_prefix.push_back(Eigen::RowVectorXd::Zero(s.sum.size()) + z.row(r).cast<double>());
    }
    s.mirror_next = block_end;
  }
}

// Whitening statistics: the prior counted as prior_frames frames, plus every frame so far,
// decomposed again once the frames since the last decomposition are kStatisticsRefresh of
// the total weight (every patch early on; every few seconds an hour into a stream, when a
// patch's frames no longer move the estimate).
const LatentStatistics& CurrentStatistics(State& s) {
  if (s.known) return s.known->whitening;
  if (s.statistics_at >= 0 &&
      s.counted - s.statistics_at < kStatisticsRefresh * (s.options.prior_frames + static_cast<double>(s.statistics_at)))
    return s.statistics;
  const double n0 = s.options.prior_frames, n = static_cast<double>(s.counted);
  const Eigen::RowVectorXd mean = (n0 * s.prior_mean + s.sum) / (n0 + n);
  const Eigen::MatrixXd second = (n0 * s.prior_second + s.sum_outer) / (n0 + n);
  s.statistics = LatentStatisticsFromMoments(mean, second - mean.transpose() * mean);
  s.statistics_at = s.counted;
  return s.statistics;
}

// Cadence of the source frames up to `last` (the last kCadenceWindowSeconds of them): fixed by
// the decision it serves, not by how much has arrived.
double RecentCadence(const State& s, long last) {
  const long held = static_cast<long>(s.foot_lead.size()), first = s.frames_in - held;
  const int end = static_cast<int>(std::min<long>(held, last + 1 - first));
  const int begin = std::max(0, end - static_cast<int>(kCadenceWindowSeconds * s.fps));
  if (end - begin < kCadenceMinimumSeconds * s.fps) return 0;
  return CadenceOfFootLead(s.foot_lead.data() + begin, end - begin, s.fps);
}

// Decides every patch of a track that the available latents allow, with their seams, and
// makes the track's output frames final as far as they can be.
void AdvanceTrack(State& s, Track& track) {
  const StyleBank& bank = *track.bank;
  const int L = bank.patch_frames;
  const long latents = s.latent.end();
  const int latent_width = static_cast<int>(bank.whitened.cols());
  if (s.options.whole_clip && !s.known) return;  // decisions wait for the whole clip's statistics
  while (!track.complete) {
    const long start = track.next_start;
    // The last frame a candidate window reads: its L-th sample, (L - 1) / L of the longest
    // length in, rounded up for the interpolation.
    const int longest = WindowReach(track.lengths.back(), L);
    // The source has ended and every latent is in: the remaining patches need no more.
    const bool all_in = s.finished && latents >= s.pose.end();
    if (all_in ? start >= latents - 1 && track.patches.end() > 0 : start + longest >= latents) {
      if (all_in) track.complete = true;
      break;
    }
    // The window this patch reads, whitened with the statistics so far (a whole clip's
    // source is whitened once, and its products with the bank are shared: track.search).
    const LatentStatistics& stats = CurrentStatistics(s);
    // Candidates that keep the accumulated warp within bounds.
    const long k = track.patches.end();
    ElasticSearch search;
    for (int length : track.lengths)
      if (std::abs(static_cast<double>((k + 1) * L - (start - track.origin + length))) <= s.max_warp_frames)
        search.lengths.push_back(length);
    if (search.lengths.empty()) {
      // Past the bound already: the length that brings the warp back the most.
      int best = track.lengths.front();
      for (int length : track.lengths)
        if (std::abs(static_cast<double>((k + 1) * L - (start - track.origin + length))) <
            std::abs(static_cast<double>((k + 1) * L - (start - track.origin + best))))
          best = length;
      search.lengths = {best};
    }
    double target_length = 0;
    // The source's cadence: a known or registered source's own, else read from the last seconds.
    const bool registered = s.options.source_prior != nullptr && s.options.source_prior->cadence > 0;
    if (s.options.elastic && s.options.tempo_weight > 0 && bank.cadence > 0) {
      const double source_cadence = s.known      ? s.known->cadence
                                    : registered ? s.options.source_prior->cadence
                                                 : RecentCadence(s, start + longest + s.encoder_reach);
      target_length = TempoTargetLength(L, track.lengths, bank.cadence, source_cadence);
    }
    // Without a prior (too little source yet, or no gait) the target follows the choices, so
    // a prior that starts later pulls from where the stream is, not from its start.
    track.target_end += target_length;
    search.target_length = target_length;
    search.tempo_weight = s.options.tempo_weight;
    PatchChoice choice;
    if (track.search) {
      choice = track.search->Choose(static_cast<int>(start), search, track.target_end);
    } else {
      const long window_end = std::min(latents, start + longest + 1);
      const RowMatrixXf whitened = Whiten(stats, Rows(s.latent, start, window_end, latent_width));
      choice = ChooseElasticPatch(whitened, 0, bank, search, track.target_end - start);
    }
    choice.source_start = static_cast<int>(start);
    track.patches.push_back(choice);
    track.next_start = start + choice.source_length;
    if (target_length == 0) track.target_end = static_cast<double>(track.next_start);
    // The seam between the previous patch and this one (not in low-latency mode).
    if (k >= 1 && !s.options.low_latency) {
      std::vector<double> frames(L);
      for (int j = 0; j < L; ++j) {
        const int o = L / 2 + j;  // output offset from the start of patch k - 1
        const PatchChoice& p = o < L ? track.patches[k - 1] : track.patches[k];
        frames[j] = p.source_start + static_cast<double>(o < L ? o : o - L) * p.source_length / L;
      }
      if (track.search) {
        track.seams.push_back(track.search->MatchWindows(frames).front());
        continue;
      }
      const long from = static_cast<long>(std::floor(frames.front()));
      const long to = std::min(latents, static_cast<long>(std::ceil(frames.back())) + 2);
      const RowMatrixXf seam_window = Whiten(stats, Rows(s.latent, from, to, latent_width));
      for (double& f : frames) f -= from;
      track.seams.push_back(MatchWindows(seam_window, frames, bank).front());
    }
  }
}

// Makes final every output frame of a track whose patches (and seam) are decided.
void FinalizeTrackFrames(State& s, Track& track) {
  const StyleBank& bank = *track.bank;
  const int L = bank.patch_frames;
  const long patches = track.patches.end();
  if (patches == 0) return;
  // Frames of patch k's second half need seam k, which exists once patch k + 1 does.
  long final_end;
  if (s.options.low_latency || (track.complete)) final_end = patches * L;
  else final_end = (patches - 1) * L + L / 2;
  const double last_source = static_cast<double>(s.latent.end() - 1);
  for (long t = track.final_end; t < final_end; ++t) {
    const long k = t / L;
    const int i = static_cast<int>(t % L);
    const PatchChoice& p = track.patches[k];
    const double source = p.source_start + static_cast<double>(i) * p.source_length / L;
    if (track.complete && source > last_source + 1e-9) {
      final_end = t;
      break;
    }
    const int main_frame = bank.patch_start[p.bank_patch] + i;
    Eigen::RowVectorXf row = bank.whitened.row(main_frame);
    // How much the style frames used stand: 0 (stepping) in banks saved before it was kept.
    auto stands = [&](int frame) { return bank.standing.empty() ? 0.0 : static_cast<double>(bank.standing[frame]); };
    double h = bank.height[main_frame], v = bank.speed[main_frame], st = stands(main_frame);
    if (s.options.low_latency) {
      // Cross-fade from where the previous match would have continued in the style clip.
      if (k >= 1 && i < L / 2) {
        const int previous_start = bank.patch_start[track.patches[k - 1].bank_patch];
        const int continued = previous_start + L + i;
        const int segment_end = previous_start < bank.clip_frames ? bank.clip_frames : 2 * bank.clip_frames;
        if (continued < segment_end) {
          const float w = static_cast<float>((i + 0.5) / (L / 2.0));
          row = w * row + (1 - w) * bank.whitened.row(continued);
          h = w * h + (1 - w) * bank.height[continued];
          v = w * v + (1 - w) * bank.speed[continued];
          st = w * st + (1 - w) * stands(continued);
        }
      }
    } else {
      const long seam = i < L / 2 ? k - 1 : k;
      if (seam >= 0 && seam < track.seams.end()) {
        const int offset = i < L / 2 ? i + L / 2 : i - L / 2;
        const int seam_frame = bank.patch_start[track.seams[seam].bank_patch] + offset;
        const float w = static_cast<float>(SeamWeight(i, L));
        row = w * row + (1 - w) * bank.whitened.row(seam_frame);
        h = w * h + (1 - w) * bank.height[seam_frame];
        v = w * v + (1 - w) * bank.speed[seam_frame];
        st = w * st + (1 - w) * stands(seam_frame);
      }
    }
    Eigen::RowVectorXf coloured = row * bank.statistics.colour + bank.statistics.mean;
    if (s.options.keep_content && !s.options.whole_clip) {
      // Replace the style's slow part (trailing average) by its mean (a whole clip's, centred,
      // in CentreContent).
      track.coloured.push_back(coloured);
      track.coloured_sum += coloured;
      if (static_cast<long>(track.coloured.size()) > s.content_window) {
        track.coloured_sum -= track.coloured[track.coloured.begin()];
        track.coloured.DropBefore(track.coloured.begin() + 1);
      }
      coloured += bank.statistics.mean - track.coloured_sum / static_cast<float>(track.coloured.size());
    }
    track.latent.push_back(coloured);
    track.height.push_back(h);
    track.speed.push_back(v);
    track.standing.push_back(st);
    track.source_frame.push_back(source);
  }
  track.final_end = std::max(track.final_end, final_end);
}

// A whole clip's content term on a complete track: its slow part (a centred moving average
// of its rows, shorter at the ends) replaced by the style's mean, once.
void CentreContent(const State& s, Track& track) {
  if (!s.options.keep_content || !s.options.whole_clip || !track.complete || track.content_centred) return;
  track.content_centred = true;
  const long first = track.latent.begin(), n = track.latent.end() - first, w = s.content_window;
  if (n == 0) return;
  const Eigen::RowVectorXf& mean = track.bank->statistics.mean;
  std::vector<Eigen::RowVectorXf> prefix(n + 1, Eigen::RowVectorXf::Zero(mean.size()));
  for (long i = 0; i < n; ++i) prefix[i + 1] = prefix[i] + track.latent[first + i];
  for (long i = 0; i < n; ++i) {
    const long a = std::max(0L, i - w / 2), b = std::min(n, i - w / 2 + w);
    track.latent[first + i] += mean - (prefix[b] - prefix[a]) / static_cast<float>(b - a);
  }
}

// Source time (frames) every track has final output for.
double ResolvedSource(const State& s) {
  double resolved = INFINITY;
  for (const Track& t : s.tracks) {
    const double r = t.source_frame.size() ? t.source_frame[t.source_frame.end() - 1] : -1;
    resolved = std::min(resolved, t.complete ? INFINITY : r);
  }
  return std::min(resolved, static_cast<double>(s.latent.end() - 1));
}

// Fractional track output frame that shows source frame `f` (inverse of its time map).
double TrackFrameAt(Track& t, double f) {
  while (t.inverse_cursor + 1 < t.source_frame.end() && t.source_frame[t.inverse_cursor + 1] <= f) ++t.inverse_cursor;
  const long c = std::max(t.inverse_cursor, t.source_frame.begin());
  // Past the track's last frame (the source's final frame, which no patch starts at): the
  // source's own rate, so the stream's last source frame gets its output frame too.
  if (c + 1 >= t.source_frame.end()) return c + std::max(0.0, f - t.source_frame[c]);
  const double a = t.source_frame[c], b = t.source_frame[c + 1];
  return c + std::clamp((f - a) / (b - a), 0.0, 1.0);
}

Eigen::RowVectorXf RowAt(const Window<Eigen::RowVectorXf>& w, double at) {
  const long i = std::clamp(static_cast<long>(std::floor(at)), w.begin(), w.end() - 1);
  const float a = static_cast<float>(std::clamp(at - i, 0.0, 1.0));
  return i + 1 < w.end() ? ((1 - a) * w[i] + a * w[i + 1]).eval() : w[i];
}

double ValueAt(const Window<double>& w, double at) {
  const long i = std::clamp(static_cast<long>(std::floor(at)), w.begin(), w.end() - 1);
  const double a = std::clamp(at - i, 0.0, 1.0);
  return i + 1 < w.end() ? Lerp(w[i], w[i + 1], a) : w[i];
}

// The content window at source frame f (frames): content_window, shortened toward
// turn_content_window as the root turns faster, its heading read over kTurnReachSeconds either
// side (a whole clip) or twice that back (a stream).
long ContentWindowAt(const State& s, long f) {
  if (s.turn_content_window == s.content_window) return s.content_window;
  const long reach = s.turn_reach;
  const long a = std::max(s.heading.begin(), s.options.whole_clip ? f - reach : f - 2 * reach);
  const long b = std::min(s.heading.end() - 1, s.options.whole_clip ? f + reach : f);
  if (b <= a) return s.content_window;
  const double rate = std::abs(s.heading[b] - s.heading[a]) * s.fps / static_cast<double>(b - a);
  const double x = std::clamp((rate - kTurnRateFrom) / (kTurnRateFull - kTurnRateFrom), 0.0, 1.0);
  return std::lround(s.content_window + x * (s.turn_content_window - s.content_window));
}

// The source's slow latent component at source frame f: trailing average minus the
// symmetric (source and mirror) mean.
Eigen::RowVectorXf SlowComponent(const State& s, long f) {
  const long w = ContentWindowAt(s, f);
  if (s.options.whole_clip) {
    // Centred, as every frame is there: rows [a, b) around f, shorter at the clip's ends.
    const long a = std::max(0L, f - w / 2);
    const long b = std::min(s.latent.end(), f - w / 2 + w);
    Eigen::RowVectorXf sum = s.latent_trailing_sum[b - 1];
    if (a > 0) sum -= s.latent_trailing_sum[a - 1];
    return sum / static_cast<float>(b - a) - s.known->symmetric_mean;
  }
  const long last = std::min(f, s.latent_trailing_sum.end() - 1);
  const long first = std::max(s.latent_trailing_sum.begin(), last - w);
  Eigen::RowVectorXf average = (s.latent_trailing_sum[last] - s.latent_trailing_sum[first]) /
                               static_cast<float>(std::max(1L, last - first));
  if (last == first) average = s.latent[last];
  if (s.known) return average - s.known->symmetric_mean;
  // The symmetric mean as of kSymmetricDelay frames back, where the mirrored stream's
  // latents are always computed already, so the result does not depend on how the frames
  // were split into messages; the symmetric prior counts as prior_frames frames.
  const long q = f - kSymmetricDelay;
  Eigen::RowVectorXd source_sum = Eigen::RowVectorXd::Zero(average.size()), mirror_sum = source_sum;
  double source_count = 0, mirror_count = 0;
  if (q >= s.latent_trailing_sum.begin()) {
    source_sum = s.latent_trailing_sum[q].cast<double>();
    source_count = static_cast<double>(q + 1);
  }
  const long m = std::min(q / kMirrorStride, s.mirror_prefix.end() - 1);
  if (q >= 0 && m >= s.mirror_prefix.begin()) {
    mirror_sum = s.mirror_prefix[m];
    mirror_count = static_cast<double>(m + 1);
  }
  const Eigen::RowVectorXd prior = s.symmetric_prior.cast<double>();
  const double n0 = s.symmetric_prior_frames;
  const Eigen::RowVectorXd symmetric = 0.5 * ((n0 * prior + source_sum) / (n0 + source_count) +
                                              (n0 * prior + mirror_sum) / (n0 + mirror_count));
  return average - symmetric.cast<float>();
}

// How much source frame `f` (fractional, within the frames read) stands.
float StandingAt(const State& s, double f) {
  if (s.standing.size() == 0) return 0;
  const long i = std::clamp(static_cast<long>(std::floor(f)), s.standing.begin(), s.standing.end() - 1);
  if (i + 1 >= s.standing.end()) return s.standing[i];
  const float a = static_cast<float>(std::clamp(f - i, 0.0, 1.0));
  return (1 - a) * s.standing[i] + a * s.standing[i + 1];
}

// The blend weights at source time `seconds` (read standing there), gated by the styles'
// stances (WeightedStyle::stance: the ungated weights where every gated one is 0), normalised.
std::vector<double> NormalisedWeights(const State& s, double seconds) {
  std::vector<double> w(s.weights.size());
  double total = 0;
  for (std::size_t i = 0; i < w.size(); ++i) total += w[i] = std::max(0.0, s.weights[i].At(seconds));
  if (s.gated) {
    const double standing = StandingAt(s, seconds * s.fps);
    std::vector<double> gated = w;
    double gated_total = 0;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (s.stances[i] == Stance::kStanding) gated[i] *= standing;
      if (s.stances[i] == Stance::kStepping) gated[i] *= 1 - standing;
      gated_total += gated[i];
    }
    if (gated_total > 0) {
      w.swap(gated);
      total = gated_total;
    }
  }
  for (double& v : w) v = total > 0 ? v / total : 1.0 / w.size();
  return w;
}

// Reads the gesture term of the source frames up to `last` (whose standing is read), each
// once and in order: each arm's gesture weight (arm_reach.h) against each style's clip, as far
// as the frames go; then the styles' mix by the blend weights at the frame, held over the
// gesture: the largest within kGestureHold frames back and the encoder's reach ahead (frames a
// stream always has), so a wave's low points keep the source's arm.
void ReadGestures(State& s, long last) {
  if (!s.arms) return;
  for (Track& t : s.tracks)
    for (long f = t.gesture_raw.end(); f < s.reach.end(); ++f)
      t.gesture_raw.push_back({GestureWeight(t.bank->arm_reach, s.reach[f], 0, s.options.gesture_near, s.options.gesture_far),
                               GestureWeight(t.bank->arm_reach, s.reach[f], 1, s.options.gesture_near, s.options.gesture_far)});
  for (long f = s.gesture.end(); f <= last && f < s.reach.end(); ++f) {
    const std::vector<double> w = NormalisedWeights(s, f / s.fps);
    std::array<float, 2> g = {0, 0};
    for (long u = f - kGestureHold; u <= f + s.encoder_reach && u < s.reach.end(); ++u) {
      std::array<float, 2> mixed = {0, 0};
      for (std::size_t i = 0; i < w.size(); ++i) {
        const Track& t = s.tracks[i];
        if (w[i] > 0 && u >= t.gesture_raw.begin())
          for (int arm = 0; arm < 2; ++arm) mixed[arm] += static_cast<float>(w[i]) * t.gesture_raw[u][arm];
      }
      for (int arm = 0; arm < 2; ++arm) g[arm] = std::max(g[arm], mixed[arm]);
    }
    s.gesture.push_back(g);
  }
}

// Each arm's gesture weight at source frame `f` (fractional, within the frames read).
std::array<float, 2> GestureAt(const State& s, double f) {
  if (s.gesture.size() == 0) return {0, 0};
  const long i = std::clamp(static_cast<long>(std::floor(f)), s.gesture.begin(), s.gesture.end() - 1);
  if (i + 1 >= s.gesture.end()) return s.gesture[i];
  const float a = static_cast<float>(std::clamp(f - i, 0.0, 1.0));
  return {(1 - a) * s.gesture[i][0] + a * s.gesture[i + 1][0], (1 - a) * s.gesture[i][1] + a * s.gesture[i + 1][1]};
}

// Reads the standing term of the source frames up to `last`, each once and in order, from
// the frames the foot lead holds (a stream has the encoder's reach ahead of the mixer).
void ReadStanding(State& s, long last) {
  if (!s.read_standing) return;
  const long lead_base = s.frames_in - static_cast<long>(s.foot_lead.size());  // frame of foot_lead[0]
  for (long f = s.standing.end(); f <= last && f < s.frames_in; ++f) {
    const long from = std::max(f - kStandingReachFrames, lead_base), to = std::min(f + s.encoder_reach, s.frames_in - 1);
    double low = s.foot_lead[from - lead_base], high = low;
    for (long u = from + 1; u <= to; ++u) {
      low = std::min(low, s.foot_lead[u - lead_base]);
      high = std::max(high, s.foot_lead[u - lead_base]);
    }
    const float standing = static_cast<float>(StandingOfLeadRange(high - low));
    s.standing.push_back(standing);
    if (s.standing_take) {
      const bool first = s.standing_pose_sum.size() == 0;
      const Eigen::RowVectorXd row = static_cast<double>(standing) * s.pose[f].cast<double>();
      s.standing_pose_sum.push_back(first ? row : (s.standing_pose_sum[f - 1] + row).eval());
      s.standing_weight_sum.push_back((first ? 0.0 : s.standing_weight_sum[f - 1]) + standing);
    }
  }
}

// The styles' hold on the gait (timing, root height and stride) at `seconds`: `weights`, the
// blend weights times each style's share of the legs, normalised, and `share`, the largest
// share of the legs among the styles with a weight (1 without masks; 0: the source's gait),
// less the gesture the arms make (a gesture keeps the source's timing); `legs`, that share
// before the gesture (the legs still take the style: the foot clean-up's weight).
struct Gait {
  std::vector<double> weights;
  double share = 0, legs = 0;
};
Gait GaitAt(const State& s, double seconds) {
  Gait g;
  g.weights = NormalisedWeights(s, seconds);
  double total = 0;
  for (std::size_t i = 0; i < g.weights.size(); ++i) {
    const double legs = s.tracks[i].GaitAt(seconds);
    if (g.weights[i] > 0) g.share = std::max(g.share, legs);
    total += g.weights[i] *= legs;
  }
  if (!(total > 1e-9)) return {};
  for (double& v : g.weights) v /= total;
  const std::array<float, 2> gesture = GestureAt(s, seconds * s.fps);
  g.legs = g.share;
  g.share *= 1 - std::max(gesture[0], gesture[1]);
  return g;
}

// Extends the output time base over the resolved source frames and mixes every output
// frame that now falls inside it.
void Mix(State& s) {
  const double resolved = ResolvedSource(s);
  if (resolved < 0) return;
  const long n = static_cast<long>(s.tracks.size());
  // Output frame of every resolved source frame: integral of the mixed playback rate.
  while (s.output_at.end() <= static_cast<long>(std::floor(resolved))) {
    const long f = s.output_at.end();
    for (long i = 0; i < n; ++i) s.track_at[i].push_back(TrackFrameAt(s.tracks[i], static_cast<double>(f)));
    if (f == 0) {
      s.output_at.push_back(0);
      continue;
    }
    ReadStanding(s, f);
    ReadGestures(s, f);
    const double mid = (f - 0.5) / s.fps;
    const Gait gait = GaitAt(s, mid);
    const double a = s.strength.At(mid) * gait.share;
    double rate = 0;
    for (std::size_t i = 0; i < gait.weights.size(); ++i)
      rate += gait.weights[i] * (f - 1 >= s.track_at[i].begin() ? s.track_at[i][f] - s.track_at[i][f - 1] : 1.0);
    s.output_at.push_back(s.output_at[f - 1] + (1 - a) + a * rate);
  }
  const long last = s.output_at.end() - 1;
  const int width = static_cast<int>(s.latent[s.latent.begin()].size());
  while (s.mixed_end <= static_cast<long>(std::floor(s.output_at[last] + 1e-6))) {
    const long t = s.mixed_end;
    // Source frame of output frame t (the inverse of output_at).
    long f = std::max(s.output_at.begin(), s.mixed_source.size() ? static_cast<long>(s.mixed_source[t - 1]) : 0L);
    while (f + 1 <= last && s.output_at[f + 1] <= t) ++f;
    const double span = f + 1 <= last ? s.output_at[f + 1] - s.output_at[f] : 1;
    const double source = std::min(static_cast<double>(last), f + (span > 0 ? (t - s.output_at[f]) / span : 0));
    const double seconds = source / s.fps;
    const double a = s.strength.At(seconds);
    const std::vector<double> w = NormalisedWeights(s, seconds);
    const Gait gait = GaitAt(s, seconds);
    // Where the source stands and the style frames used step (their legs would walk on the
    // spot), the standing term keeps the source's legs (KeepStanding) and its root's height
    // and stride; where the style frames stand too, their legs already stand in the style.
    double style_standing = 0;
    if (!gait.weights.empty())
      for (long i = 0; i < n; ++i)
        if (s.stances[i] != Stance::kStanding)  // a standing take's legs are the term's (StanceAt)
          style_standing += gait.weights[i] * ValueAt(s.tracks[i].standing, ValueAt(s.track_at[i], source));
    const double keep = s.standing_channels.size() ? StandingAt(s, source) * (1 - style_standing) : 0.0;
    // The styles' strength on the root's height and stride.
    const double e = a * gait.share * (1 - keep);
    const Eigen::RowVectorXf slow = s.options.keep_content ? SlowComponent(s, static_cast<long>(std::lround(source)))
                                                           : Eigen::RowVectorXf::Zero(width);
    const Eigen::RowVectorXf own = RowAt(s.latent, source);
    Eigen::RowVectorXf styled = slow;
    double h = 0, v = 0;
    for (long i = 0; i < n; ++i) {
      const double u = ValueAt(s.track_at[i], source);
      const Eigen::RowVectorXf row = RowAt(s.tracks[i].latent, u);
      if (s.masked) s.layers[i].mixed.push_back(static_cast<float>(1 - a) * own + static_cast<float>(a) * (slow + row));
      styled += static_cast<float>(w[i]) * row;
      if (!gait.weights.empty()) {
        h += gait.weights[i] * ValueAt(s.tracks[i].height, u);
        v += gait.weights[i] * ValueAt(s.tracks[i].speed, u);
      }
    }
    if (!s.masked) s.layers[0].mixed.push_back(static_cast<float>(1 - a) * own + static_cast<float>(a) * styled);
    s.mixed_height.push_back((1 - e) * ValueAt(s.height, source) + e * h);
    s.mixed_source.push_back(source);
    s.mixed_strength.push_back(e);
    s.mixed_legs.push_back(a * gait.legs);
    s.mixed_speed.push_back(v);
    s.mixed_standing.push_back(keep);
    ++s.mixed_end;
  }
}

// With body masks: output frame t's pose from its decoded layers (row r of each): per channel,
// the styles that have a weight blended by weight times mask, taking the largest of their
// masks' share; the source's reconstruction (`source`, at t's source time) the rest.
Eigen::RowVectorXf CombineLayers(State& s, const std::vector<RowMatrixXf>& y, int r, long t,
                                 const Eigen::RowVectorXf& source) {
  const std::vector<double> w = NormalisedWeights(s, s.mixed_source[t] / s.fps);
  const Eigen::Index width = y[0].cols();
  Eigen::RowVectorXf sum = Eigen::RowVectorXf::Zero(width), total = sum, cover = sum;
  for (std::size_t i = 0; i < s.tracks.size(); ++i) {
    if (!(w[i] > 0)) continue;
    const Eigen::RowVectorXf m = s.tracks[i].MaskAt(s.mixed_source[t] / s.fps);
    sum += (static_cast<float>(w[i]) * m).cwiseProduct(y[i].row(r));
    total += static_cast<float>(w[i]) * m;
    cover = cover.cwiseMax(m);
  }
  const Eigen::RowVectorXf styled = (total.array() > 0).select(sum.array() / total.array().max(1e-12f), 0.0f).matrix();
  s.decoded_share.push_back(static_cast<float>(s.strength.At(s.mixed_source[t] / s.fps)) * cover);
  return cover.cwiseProduct(styled) + (Eigen::RowVectorXf::Ones(width) - cover).cwiseProduct(source);
}

// With masks: decodes the source's own latents whose decoder window is complete, into
// source_decoded (its reconstruction, by source frame).
void DecodeSource(State& s) {
  const long end = s.latent.end();
  if (s.source_hidden.end() < end) {
    const RowMatrixXf v = DecoderHiddenRows(*s.kernels, Rows(s.latent, s.source_hidden.end(), end, s.kernels->latent()));
    for (int r = 0; r < v.rows(); ++r) s.source_hidden.push_back(v.row(r));
  }
  const long ready = s.finished ? end : end - s.decoder_reach;
  const long first = s.source_decoded.end();
  if (ready <= first) return;
  const int pad = s.kernels->kernel() / 2;
  const long from = std::max(0L, first - pad);
  const RowMatrixXf context = Context(s.source_hidden, from, ready + pad, !s.finished && s.decoder_reach < pad);
  const RowMatrixXf y = s.model->normalisation.Undo(DecodeWindowFromHidden(
      *s.kernels, context, static_cast<int>(first - from), static_cast<int>(ready - first)));
  for (int r = 0; r < y.rows(); ++r) s.source_decoded.push_back(y.row(r));
}

// Decodes mixed rows whose decoder window is complete, every layer, and combines the layers
// (with masks). A mixed row's decoder hidden row is computed once, when the row is first
// needed, and kept for the windows that reach it.
void DecodeAvailable(State& s) {
  const long end = s.layers.back().mixed.end();
  long ready = s.finished ? end : end - s.decoder_reach;
  const long first = s.decoded.end();
  if (s.masked) {
    DecodeSource(s);
    // An output frame waits for the source frames around the one it shows.
    while (ready > first && !s.finished &&
           static_cast<long>(std::ceil(s.mixed_source[ready - 1])) >= s.source_decoded.end())
      --ready;
  }
  if (ready <= first) return;
  const int pad = s.kernels->kernel() / 2;
  const long from = std::max(0L, first - pad);
  std::vector<RowMatrixXf> y;
  for (State::Layer& layer : s.layers) {
    if (layer.decoder_rows.end() < end) {
      const RowMatrixXf v = DecoderHiddenRows(*s.kernels, Rows(layer.mixed, layer.decoder_rows.end(), end, s.kernels->latent()));
      for (int r = 0; r < v.rows(); ++r) layer.decoder_rows.push_back(v.row(r));
    }
    const RowMatrixXf context = Context(layer.decoder_rows, from, ready + pad, !s.finished && s.decoder_reach < pad);
    y.push_back(s.model->normalisation.Undo(DecodeWindowFromHidden(
        *s.kernels, context, static_cast<int>(first - from), static_cast<int>(ready - first))));
  }
  for (int r = 0; r < y[0].rows(); ++r)
    s.decoded.push_back(s.masked ? CombineLayers(s, y, r, first + r, RowAt(s.source_decoded, s.mixed_source[first + r]))
                                 : y[0].row(r).eval());
}

// RootMode::kStyleStride: the source frame whose point on the path the root of output frame
// t has reached, advancing at the mix of the source's step and the style's speed (whole
// clips only: every mixed frame exists). Called once per output frame, in order.
double StrideFrame(State& s, long t) {
  const double d = s.travelled;
  while (s.distance_cursor + 1 < s.distance.end() && s.distance[s.distance_cursor + 1] < d) ++s.distance_cursor;
  const long i = s.distance_cursor;
  double frame = static_cast<double>(i);
  if (i + 1 < s.distance.end() && d > s.distance[i]) {
    const double span = s.distance[i + 1] - s.distance[i];
    frame = span > 0 ? i + std::min(1.0, (d - s.distance[i]) / span) : i + 1.0;
  }
  const double a = s.mixed_strength[t];
  const double source_step =
      t + 1 < s.mixed_source.end() ? ValueAt(s.distance, s.mixed_source[t + 1]) - ValueAt(s.distance, s.mixed_source[t]) : 0;
  s.travelled += (1 - a) * source_step + a * s.mixed_speed[t];
  return frame;
}

// The gesture term on output frame t's pose: each arm toward the source's own (arm_reach.h
// MoveArmToward) by its gesture weight times the style's share of it (the strength; with
// masks, the upper arm's share).
void KeepGestures(const State& s, long t, Eigen::RowVectorXf* pose) {
  if (!s.arms) return;
  const double source = s.mixed_source[t];
  const std::array<float, 2> g = GestureAt(s, source);
  if (!(g[0] > 0 || g[1] > 0)) return;
  const Eigen::RowVectorXf own = s.model->normalisation.Undo(RowMatrixXf(RowAt(s.pose, source)));
  for (int a = 0; a < 2; ++a) {
    const ArmChains::Arm& arm = s.arms->arms[a];
    const int upper = arm.rotating[arm.upper];
    const float share = s.masked && upper >= 0 ? s.decoded_share[t][3 * upper]
                                               : static_cast<float>(s.strength.At(source / s.fps));
    if (g[a] * share > 0) MoveArmToward(*s.layout, *s.arms, a, g[a] * share, own, pose);
  }
}

// The source's mean posture over the frames up to `f` (fractional, within those read),
// weighted by how much each stands, in feature units; the model's mean posture before any
// frame stands.
Eigen::RowVectorXf SourceStandingPose(const State& s, double f) {
  if (s.standing_weight_sum.size() == 0) return s.model_mean_pose;
  const long i = std::clamp(static_cast<long>(std::floor(f)), s.standing_weight_sum.begin(), s.standing_weight_sum.end() - 1);
  const double weight = s.standing_weight_sum[i];
  if (!(weight > 1e-6)) return s.model_mean_pose;
  const RowMatrixXf mean = (s.standing_pose_sum[i] / weight).cast<float>();
  return s.model->normalisation.Undo(mean);
}

// The stance a standing source takes at source time `seconds`: each style's mean posture
// (StyleBank::mean_pose) less the model's, mixed per channel as the styles are (blend weight
// times mask). Both means are walks' where the style clip walks, so what walking does to a
// posture cancels and what the style does to it stays (a stance read from the stylised output
// itself keeps the walk's: bench/RESULTS.md). A standing take (Stance::kStanding) is measured
// against the source's own standing posture so far instead: both stand, so what standing does
// cancels.
Eigen::RowVectorXf StanceAt(const State& s, double seconds) {
  const std::vector<double> w = NormalisedWeights(s, seconds);
  const Eigen::Index width = s.model_mean_pose.size();
  Eigen::RowVectorXf sum = Eigen::RowVectorXf::Zero(width), total = sum;
  for (std::size_t i = 0; i < s.tracks.size(); ++i) {
    if (!(w[i] > 0)) continue;
    const Eigen::RowVectorXf m = static_cast<float>(w[i]) * s.tracks[i].MaskAt(seconds);
    const Eigen::RowVectorXf& mean = s.tracks[i].bank->mean_pose;
    const Eigen::RowVectorXf base =
        s.stances[i] == Stance::kStanding ? SourceStandingPose(s, seconds * s.fps) : s.model_mean_pose;
    if (mean.size() == width) sum += m.cwiseProduct(mean - base);  // older banks: none
    total += m;
  }
  return (total.array() > 0).select(sum.array() / total.array().max(1e-12f), 0.0f).matrix();
}

// The standing term on output frame t's pose: the pelvis and the legs toward the source's own
// plus the style's stance (StanceAt), by how much the source stands there times the style's
// share of each channel (the strength; with masks, the decoded share), so a standing
// source's feet stay planted; the spine's rotation makes up for the pelvis's change, so the
// chest, the arms and the head stay where the style put them (a gesture's hand too).
void KeepStanding(State& s, long t, Eigen::RowVectorXf* pose) {
  if (s.standing_channels.size() == 0) return;
  const double source = s.mixed_source[t];
  const float w = static_cast<float>(s.mixed_standing[t]);
  if (!(w > 0)) return;
  Eigen::RowVectorXf own = s.model->normalisation.Undo(RowMatrixXf(RowAt(s.pose, source)));
  const std::vector<Quat>& reference = s.layout->reference;
  auto rotation = [&](int i) { return reference[i] * QuatFromExpMap(pose->segment<3>(3 * i).transpose().cast<double>()); };
  const int pelvis = s.standing_pelvis, spine = s.standing_spine;
  const Quat chest_side = rotation(pelvis) * rotation(spine);  // the spine in the pelvis's parent
  own += StanceAt(s, source / s.fps);
  const Eigen::RowVectorXf share = s.masked ? Eigen::RowVectorXf(s.decoded_share[t])
                                            : Eigen::RowVectorXf::Constant(pose->size(), static_cast<float>(s.strength.At(source / s.fps)));
  *pose += (w * s.standing_channels.cwiseProduct(share)).cwiseProduct(own - *pose);
  const Quat spine_local = reference[spine].conjugate() * rotation(pelvis).conjugate() * chest_side;
  const Vec3 previous = pose->segment<3>(3 * spine).transpose().cast<double>();
  pose->segment<3>(3 * spine) = ContinuousExpMap(spine_local.normalized(), previous).transpose().cast<float>();
}

// The standing term's joints (KeepStanding): none when the model's skeleton has no humanoid
// rig or its spine does not hang from its pelvis.
void FindStandingJoints(const Model& model, State* s) {
  auto rig = ModelRig(model);
  if (!rig.ok()) return;
  const FeatureLayout& layout = model.layout;
  auto row = [&](int joint) {
    const auto it = std::find(layout.rotating_joints.begin(), layout.rotating_joints.end(), joint);
    return it == layout.rotating_joints.end() ? -1 : static_cast<int>(it - layout.rotating_joints.begin());
  };
  const int pelvis = rig->joint(Role::kPelvis), spine = rig->joint(Role::kSpine);
  if (pelvis < 0 || spine < 0 || layout.skeleton.parents[spine] != pelvis || row(pelvis) < 0 || row(spine) < 0) return;
  auto legs = MakeBodyMask(model, "legs");
  if (!legs.ok()) return;
  BodyMask channels = *std::move(legs);
  for (int j = 0; j < layout.skeleton.num_joints(); ++j)  // the legs whole, the thighs' seam too
    channels.joint_weight[j] = j == pelvis || channels.joint_weight[j] > 0 ? 1.0f : 0.0f;
  s->standing_channels = ChannelMask(layout, channels);
  s->standing_pelvis = row(pelvis);
  s->standing_spine = row(spine);
  s->model_mean_pose = model.normalisation.mean.transpose();
}

// Emits every output frame whose smoothing window is decoded.
void Emit(State& s, std::vector<StreamFrame>* out) {
  const long ready = s.finished ? s.decoded.end() : s.decoded.end() - s.smoothing_reach;
  const double sigma = s.options.smoothing_frames;
  const FeatureLayout& layout = *s.layout;
  const Vec3 offset = TrajectoryAncestorsOffset(layout);
  const int J = layout.skeleton.num_joints(), tj = layout.trajectory_joint;
  for (; s.emitted < ready; ++s.emitted) {
    const long t = s.emitted;
    Eigen::RowVectorXf pose = s.decoded[t];
    if (sigma > 0 && s.smoothing_reach > 0) {
      Eigen::RowVectorXf smooth = Eigen::RowVectorXf::Zero(pose.size());
      double total = 0;
      for (int k = -s.smoothing_reach; k <= s.smoothing_reach; ++k) {
        const long u = std::clamp(t + k, s.decoded.begin(), s.decoded.end() - 1);
        const double g = std::exp(-0.5 * k * k / (sigma * sigma));
        smooth += static_cast<float>(g) * s.decoded[u];
        total += g;
      }
      smooth /= static_cast<float>(total);
      if (s.masked) {
        const Eigen::RowVectorXf& a = s.decoded_share[t];
        pose += a.cwiseProduct(smooth - pose);
      } else {
        const float a = static_cast<float>(s.strength.At(s.mixed_source[t] / s.fps));
        pose = (1 - a) * pose + a * smooth;
      }
    }
    const double source = s.mixed_source[t];
    KeepGestures(s, t, &pose);
    KeepStanding(s, t, &pose);
    const double root_frame = s.options.root == RootMode::kStyleStride ? StrideFrame(s, t) : source;
    StreamFrame frame;
    frame.source_time = source / s.fps;
    frame.strength = s.mixed_legs[t];
    frame.rotations.assign(J, Quat::Identity());
    frame.translations = layout.skeleton.offsets;
    const double heading = ValueAt(s.heading, root_frame);
    const Quat heading_rotation = QuatFromAxisAngle(kUp, heading);
    s.local_rotations.resize(layout.rotating_joints.size());
    QuatsFromExpMaps(static_cast<int>(s.local_rotations.size()), pose.data(), s.local_rotations.data());
    for (std::size_t i = 0; i < layout.rotating_joints.size(); ++i) {
      const int j = layout.rotating_joints[i];
      Quat q = layout.reference[i] * s.local_rotations[i];
      if (j == tj) q = heading_rotation * q;
      frame.rotations[j] = q.normalized();
    }
    const Vec3 p(ValueAt(s.x, root_frame), s.mixed_height[t], ValueAt(s.z, root_frame));
    frame.translations[tj] = p - offset;
    if (!s.feet) {
      out->push_back(std::move(frame));
      ++s.handed_out;
      continue;
    }
    s.held_source_time.push_back(frame.source_time);
    s.feet->Push({std::move(frame.rotations), std::move(frame.translations)}, s.mixed_legs[t], &s.cleaned);
  }
  if (!s.feet) return;
  if (s.finished) s.feet->Finish(&s.cleaned);
  for (FramePose& pose : s.cleaned) {
    out->push_back({std::move(pose.rotations), std::move(pose.translations), s.held_source_time.front()});
    s.held_source_time.pop_front();
    ++s.handed_out;
  }
  s.cleaned.clear();
}

// Drops what no future output can need.
void Trim(State& s) {
  const long keep_source = static_cast<long>(
      std::floor(std::min(s.mixed_source.size() ? s.mixed_source[s.mixed_source.end() - 1] : 0.0,
                          static_cast<double>(s.latent.end()))) - 2 * s.content_window - 2 * kSymmetricDelay);
  long oldest_needed = keep_source;
  for (const Track& t : s.tracks) oldest_needed = std::min(oldest_needed, t.next_start - 2 * t.lengths.back());
  if (oldest_needed > 0) {
    s.pose.DropBefore(oldest_needed);
    s.mirrored_pose.DropBefore(std::min(oldest_needed, s.mirror_next - 16));
    s.x.DropBefore(oldest_needed);
    s.z.DropBefore(oldest_needed);
    s.heading.DropBefore(oldest_needed);
    s.height.DropBefore(oldest_needed);
    s.source_hidden.DropBefore(oldest_needed);
    s.source_decoded.DropBefore(oldest_needed);
    s.reach.DropBefore(oldest_needed - kGestureHold);  // a style added later reads its gestures from there
    s.gesture.DropBefore(oldest_needed);
    for (Track& t : s.tracks) t.gesture_raw.DropBefore(oldest_needed - kGestureHold);
    s.standing.DropBefore(oldest_needed);
    s.standing_pose_sum.DropBefore(oldest_needed);
    s.standing_weight_sum.DropBefore(oldest_needed);
    // The style-stride root reads the path from its cursor on (whole clips only); the
    // source root never reads it, and a stream's path must not grow with the stream.
    s.distance.DropBefore(s.options.root == RootMode::kStyleStride ? std::min(oldest_needed, s.distance_cursor)
                                                                   : oldest_needed);
    s.latent.DropBefore(oldest_needed);
    s.latent_trailing_sum.DropBefore(oldest_needed);
    s.mirror_prefix.DropBefore(oldest_needed / kMirrorStride - 1);
    s.output_at.DropBefore(oldest_needed);
    for (auto& w : s.track_at) w.DropBefore(oldest_needed);
  }
  for (std::size_t i = 0; i < s.tracks.size(); ++i) {
    Track& t = s.tracks[i];
    const long oldest_frame = s.track_at[i].size() ? static_cast<long>(s.track_at[i][s.track_at[i].begin()]) - 2 : 0;
    if (oldest_frame > 0) {
      t.latent.DropBefore(oldest_frame);
      t.height.DropBefore(oldest_frame);
      t.speed.DropBefore(oldest_frame);
      t.standing.DropBefore(oldest_frame);
      t.source_frame.DropBefore(oldest_frame);
      t.inverse_cursor = std::max(t.inverse_cursor, t.source_frame.begin());
    }
    const long L = t.bank->patch_frames;
    t.patches.DropBefore(oldest_frame / L - 2);
    t.seams.DropBefore(oldest_frame / L - 3);
  }
  const long keep_output = s.emitted - 16;
  for (State::Layer& layer : s.layers) {
    layer.mixed.DropBefore(std::min(keep_output - 16, layer.decoder_rows.end()));
    layer.decoder_rows.DropBefore(keep_output - 16);
  }
  s.mixed_source.DropBefore(keep_output);
  s.mixed_height.DropBefore(keep_output);
  s.mixed_strength.DropBefore(keep_output);
  s.mixed_legs.DropBefore(keep_output);
  s.mixed_speed.DropBefore(keep_output);
  s.mixed_standing.DropBefore(keep_output);
  s.decoded.DropBefore(keep_output);
  s.decoded_share.DropBefore(keep_output);
}

void Run(State& s, std::vector<StreamFrame>* out) {
  EncodeAvailable(s);
  for (Track& t : s.tracks) {
    AdvanceTrack(s, t);  // a finished source lets the last patches be decided
    FinalizeTrackFrames(s, t);
    CentreContent(s, t);
  }
  Mix(s);
  DecodeAvailable(s);
  Emit(s, out);
  Trim(s);
}

// A source known to have no gait (a standing gesture: no clear cadence) keeps its own timing:
// a walking style's elastic choices would only warp it (a wave's period by the stretch).
void KeepTimingWithoutGait(State& s) {
  if (!s.known || s.known->cadence > 0) return;
  for (Track& t : s.tracks) t.lengths = {t.bank->patch_frames};
}

// A clip's statistics from the running sums of its latents (the mean and covariance as
// FitLatentStatistics has them) and its mirror's mean latent.
SourceStatistics FromSums(const Eigen::RowVectorXd& sum, const Eigen::MatrixXd& sum_outer, long frames,
                          const Eigen::RowVectorXd& mirror_mean, double cadence) {
  const double n = static_cast<double>(frames);
  const Eigen::RowVectorXd mean = sum / n;
  SourceStatistics out;
  out.whitening = LatentStatisticsFromMoments(mean, sum_outer / n - mean.transpose() * mean);
  out.symmetric_mean = (0.5 * (mean + mirror_mean)).cast<float>();
  out.cadence = cadence;
  return out;
}

}  // namespace

absl::StatusOr<SourceStatistics> SourceStatisticsOf(const Model& model, const Clip& source) {
  const FeatureLayout& layout = model.layout;
  std::optional<Clip> resampled;
  if (!SameFrameRate(source.frame_rate, layout.frame_rate)) resampled = Resample(source, layout.frame_rate);
  const Clip& clip = resampled ? *resampled : source;
  auto features = ToFeatures(layout, clip);
  if (!features.ok()) return features.status();
  auto mirrored = ToFeatures(layout, MirrorClip(MakeMirror(layout), layout, clip));
  if (!mirrored.ok()) return mirrored.status();
  const Eigen::MatrixXd z = EncodeFeatures(model, *features).cast<double>();
  const Eigen::RowVectorXd mirror_mean =
      MeanLatent(model.weights, model.normalisation.Apply(mirrored->pose), kMirrorStride).cast<double>();
  return FromSums(z.colwise().sum(), z.transpose() * z, z.rows(), mirror_mean, Cadence(layout, clip));
}

StreamStylizer::StreamStylizer(std::unique_ptr<State> state) : state_(std::move(state)) {}
StreamStylizer::~StreamStylizer() = default;

absl::StatusOr<std::unique_ptr<StreamStylizer>> StreamStylizer::Create(const Model& model,
                                                                       std::vector<const StyleBank*> styles,
                                                                       std::vector<double> weights,
                                                                       const StreamOptions& options) {
  if (weights.size() != styles.size())
    return absl::InvalidArgumentError(absl::StrCat("expected ", styles.size(), " weights (one per style), got ", weights.size()));
  std::vector<WeightedStyle> weighted;
  double total = 0;
  for (std::size_t i = 0; i < styles.size(); ++i) {
    weighted.push_back({styles[i], Curve::Constant(weights[i])});
    total += weights[i];
  }
  if (!styles.empty() && !(total > 0)) return absl::InvalidArgumentError("the style weights sum to zero");
  return Create(model, weighted, Curve::Constant(options.strength), options);
}

absl::StatusOr<std::unique_ptr<StreamStylizer>> StreamStylizer::Create(const Model& model,
                                                                       const std::vector<WeightedStyle>& weighted,
                                                                       const Curve& strength,
                                                                       const StreamOptions& options) {
  StylizeOptions offline;
  static_cast<ConverterOptions&>(offline) = options;
  offline.strength = strength;
  if (auto status = CheckStylizeRequest(model, weighted, offline); !status.ok()) return status;
  if (!options.whole_clip && !(options.max_warp_seconds > 0 && options.max_warp_seconds <= kMaxWarpSeconds))
    return absl::InvalidArgumentError(absl::StrCat("max warp must be in (0, ", kMaxWarpSeconds, "] s, got ",
                                                   options.max_warp_seconds, " s"));
  if (options.root == RootMode::kStyleStride && !options.whole_clip)
    return absl::InvalidArgumentError("the style-stride root needs the whole clip (offline stylize), not a stream");
  std::vector<const StyleBank*> styles;
  for (const WeightedStyle& w : weighted) styles.push_back(w.bank);

  auto s = std::make_unique<State>();
  // Low latency works on shorter patches: the stream keeps its own re-cut copy of each bank.
  if (options.low_latency)
    for (const StyleBank*& b : styles)
      if (b->patch_frames != kLowLatencyPatch) {
        s->owned_banks.push_back(std::make_unique<StyleBank>(WithPatchFrames(*b, kLowLatencyPatch)));
        b = s->owned_banks.back().get();
      }
  s->model = &model;
  s->layout = &model.layout;
  s->options = options;
  s->fps = model.layout.frame_rate;
  s->kernels = SharedWindowKernels(model);
  s->mirror = MakeMirror(model.layout);
  const int pad = model.weights.kernel / 2;
  s->encoder_reach = options.low_latency ? std::min(kLowLatencyReach, pad) : pad;
  s->decoder_reach = s->encoder_reach;
  s->smoothing_reach = SmoothingReach(options);
  s->content_window = FramesIn(options.content_window_seconds, s->fps);
  s->turn_content_window = std::min(s->content_window, FramesIn(options.turn_content_window_seconds, s->fps));
  s->turn_reach = FramesIn(kTurnReachSeconds, s->fps);
  s->max_warp_frames = options.whole_clip ? INFINITY : options.max_warp_seconds * s->fps;
  if (options.known_source) s->known = *options.known_source;
  const int latent = model.weights.w2.rows();
  s->sum = Eigen::RowVectorXd::Zero(latent);
  s->sum_outer = Eigen::MatrixXd::Zero(latent, latent);
  // A registered source stands for itself (its clip alone, as offline), a neutral walk for
  // the source it is not; without either, the first style (its clip and mirror).
  const StyleBank* prior_bank = options.source_prior ? options.source_prior : options.neutral_prior;
  s->symmetric_prior = prior_bank ? prior_bank->statistics.mean : styles.front()->statistics.mean;
  s->symmetric_prior_frames = prior_bank ? options.prior_frames : kSymmetricPriorFrames;
  const LatentStatistics& prior = prior_bank ? prior_bank->clip_statistics : styles.front()->statistics;
  s->prior_mean = prior.mean.cast<double>();
  const Eigen::MatrixXd colour = prior.colour.cast<double>();
  s->prior_second = colour * colour + s->prior_mean.transpose() * s->prior_mean;
  s->strength = strength;
  if (options.clean_up_feet)
    s->feet = std::make_unique<FootCleaner>(model.layout, FeetOptions(options),
                                            options.whole_clip ? FootCleaner::kWholeClip : FootLookahead(options));
  s->gait_feet = FindFeet(model.layout);
  for (std::size_t i = 0; i < styles.size(); ++i) {
    Track t;
    t.bank = styles[i];
    t.lengths = TrackLengths(options, styles[i]->patch_frames, s->fps);
    t.coloured_sum = Eigen::RowVectorXf::Zero(latent);
    t.channel_mask = t.channel_mask_from = ChannelMask(model.layout, weighted[i].mask);
    t.gait = t.gait_from = weighted[i].mask.legs;
    s->masked = s->masked || !weighted[i].mask.spec.empty() || !weighted[i].mask.whole_body();
    s->tracks.push_back(std::move(t));
    s->weights.push_back(weighted[i].weight);
    s->stances.push_back(weighted[i].stance);
    s->track_at.emplace_back();
  }
  s->layers.resize(s->masked ? s->tracks.size() : 1);
  if (options.keep_gestures)
    if (auto arms = FindArmChains(model); arms.ok()) s->arms = *std::move(arms);
  if (options.keep_standing && s->gait_feet.ok()) FindStandingJoints(model, s.get());
  s->gated = std::any_of(s->stances.begin(), s->stances.end(), [](Stance t) { return t != Stance::kAny; });
  s->standing_take = std::find(s->stances.begin(), s->stances.end(), Stance::kStanding) != s->stances.end();
  s->read_standing = s->gait_feet.ok() && (s->standing_channels.size() > 0 || s->gated);
  KeepTimingWithoutGait(*s);
  return std::unique_ptr<StreamStylizer>(new StreamStylizer(std::move(s)));
}

absl::Status StreamStylizer::Push(const Clip& frames, std::vector<StreamFrame>* out) {
  State& s = *state_;
  if (s.finished) return absl::FailedPreconditionError("the stream has finished");
  if (frames.num_frames == 0) return absl::OkStatus();
  if (auto status = AppendFrames(s, frames); !status.ok()) return status;
  if (!s.options.whole_clip) Run(s, out);
  return absl::OkStatus();
}

void StreamStylizer::Finish(std::vector<StreamFrame>* out) {
  State& s = *state_;
  if (s.finished || s.frames_in == 0) {
    s.finished = true;
    return;
  }
  s.finished = true;
  if (s.options.whole_clip && !s.known) {
    EncodeAvailable(s);  // every latent and the mirror's mean; no decision yet
    const Eigen::RowVectorXd mirror_mean =
        s.mirror_prefix.size() ? (s.mirror_prefix[s.mirror_prefix.end() - 1] / static_cast<double>(s.mirror_prefix.end())).eval()
                               : (s.sum / static_cast<double>(s.counted)).eval();  // no content term: not read
    s.known = FromSums(s.sum, s.sum_outer, s.counted, mirror_mean,
                       CadenceOfFootLead(s.foot_lead.data(), static_cast<int>(s.foot_lead.size()), s.fps));
    s.whitened = Whiten(s.known->whitening, Rows(s.latent, 0, s.latent.end(), s.kernels->latent()));
    for (Track& t : s.tracks) t.search = std::make_unique<PatchSearch>(s.whitened, *t.bank);
    KeepTimingWithoutGait(s);
  }
  Run(s, out);
}

absl::Status StreamStylizer::SetStrength(double strength, double over_seconds) {
  if (!(strength >= 0 && strength <= 1))
    return absl::InvalidArgumentError(absl::StrCat("strength must be in [0, 1], got ", strength));
  if (!(over_seconds >= 0)) return absl::InvalidArgumentError("a ramp duration must be >= 0");
  State& s = *state_;
  const double now = static_cast<double>(s.frames_in) / s.fps;
  s.strength = Curve::Ramp(s.strength.At(now), strength, now, over_seconds);
  return absl::OkStatus();
}

absl::Status StreamStylizer::SetWeights(const std::vector<double>& weights, double over_seconds) {
  State& s = *state_;
  if (weights.size() != s.weights.size())
    return absl::InvalidArgumentError(absl::StrCat("expected ", s.weights.size(), " weights, got ", weights.size()));
  double total = 0;
  for (double w : weights) {
    if (!(w >= 0)) return absl::InvalidArgumentError(absl::StrCat("a weight must be >= 0, got ", w));
    total += w;
  }
  if (!(total > 0)) return absl::InvalidArgumentError("the weights sum to zero");
  if (!(over_seconds >= 0)) return absl::InvalidArgumentError("a ramp duration must be >= 0");
  const double now = static_cast<double>(s.frames_in) / s.fps;
  for (std::size_t i = 0; i < weights.size(); ++i) s.weights[i] = Curve::Ramp(s.weights[i].At(now), weights[i], now, over_seconds);
  return absl::OkStatus();
}

absl::Status StreamStylizer::SetMasks(const std::vector<BodyMask>& masks, double over_seconds) {
  State& s = *state_;
  if (!s.masked)
    return absl::FailedPreconditionError(
        "the stream was opened without body parts: give its styles parts (whole-body for the whole body) to "
        "change them live");
  if (masks.size() != s.tracks.size())
    return absl::InvalidArgumentError(absl::StrCat("expected ", s.tracks.size(), " body masks (one per style), got ",
                                                   masks.size()));
  const int joints = s.layout->skeleton.num_joints();
  for (std::size_t i = 0; i < masks.size(); ++i)
    if (!masks[i].joint_weight.empty() && static_cast<int>(masks[i].joint_weight.size()) != joints)
      return absl::InvalidArgumentError(absl::StrCat("body mask ", i, " has ", masks[i].joint_weight.size(),
                                                     " joints, the model's skeleton ", joints));
  if (!(over_seconds >= 0)) return absl::InvalidArgumentError("a ramp duration must be >= 0");
  const double now = static_cast<double>(s.frames_in) / s.fps;
  for (std::size_t i = 0; i < masks.size(); ++i) {
    Track& t = s.tracks[i];
    t.channel_mask_from = t.MaskAt(now);
    t.gait_from = t.GaitAt(now);
    t.channel_mask = ChannelMask(*s.layout, masks[i]);
    t.gait = masks[i].legs;
    t.change = Curve::Ramp(0, 1, now, over_seconds);
  }
  return absl::OkStatus();
}

int StreamStylizer::AddStyle(const StyleBank* bank) {
  State& s = *state_;
  if (s.options.low_latency && bank->patch_frames != kLowLatencyPatch) {
    s.owned_banks.push_back(std::make_unique<StyleBank>(WithPatchFrames(*bank, kLowLatencyPatch)));
    bank = s.owned_banks.back().get();
  }
  Track t;
  t.bank = bank;
  t.lengths = TrackLengths(s.options, bank->patch_frames, s.fps);
  t.coloured_sum = Eigen::RowVectorXf::Zero(s.model->weights.w2.rows());
  t.channel_mask = t.channel_mask_from = ChannelMask(*s.layout, BodyMask());
  // With masks it decodes on its own layer, its past the source's (its weight is 0 until
  // SetWeights moves to it).
  if (s.masked) s.layers.push_back(s.layers.front());
  // It joins at the last source frame the mixer has placed, with its own output frames
  // counted from there; weight 0 until SetWeights moves to it.
  t.origin = t.next_start = std::max(s.output_at.end() - 1, 0L);
  t.target_end = static_cast<double>(t.next_start);
  t.gesture_raw = Window<std::array<float, 2>>(s.reach.begin());
  s.tracks.push_back(std::move(t));
  s.weights.push_back(Curve::Constant(0));
  s.stances.push_back(Stance::kAny);
  s.track_at.emplace_back(s.output_at.end());
  KeepTimingWithoutGait(s);
  return static_cast<int>(s.tracks.size()) - 1;
}

int StreamStylizer::Lookahead() const { return Lookahead(*state_->model, state_->options); }

int StreamStylizer::Lookahead(const Model& model, const StreamOptions& options) {
  // Worst case over the patch offset of an output frame, all patches at the longest length:
  // the frame waits for the latents its (seam) patch reads, plus the encoder's reach, and for
  // the later output frames the decoder and the smoothing read (at up to `longest / L` source
  // frames each).
  const int pad = model.weights.kernel / 2;
  const int L = options.low_latency ? kLowLatencyPatch : DefaultPatchFrames(model.layout.frame_rate);
  const std::vector<int> lengths = TrackLengths(options, L, model.layout.frame_rate);
  const int encoder = options.low_latency ? std::min(kLowLatencyReach, pad) : pad;
  const int decoder = encoder;
  const int smoothing = SmoothingReach(options);
  const int foot = options.clean_up_feet ? FootLookahead(options) : 0;
  double worst = 0;
  for (int length : lengths) {
    const double rate = static_cast<double>(length) / L;
    // Source frame that must have arrived before output offset o (within a patch starting at
    // 0, the next at `length`) is final.
    auto needed = [&](int o) {
      const int k = o / L, i = o % L;
      const bool needs_next = !options.low_latency && i >= L / 2;
      return (k + (needs_next ? 1 : 0)) * length + WindowReach(lengths.back(), L) + encoder;
    };
    // The mixed time base is the track's grid (output offset o shows source o * rate) only
    // for one style at full strength: blends, a strength below 1 and the gesture term place
    // output frames between grid points, so one that needs the track up to offset o can show
    // a source time just after offset o - 1's (the stream's first frame shows 0). The wait is
    // counted from the whole source frame shown.
    for (int o = 0; o <= L; ++o) {
      const double shown = o == 0 ? 0.0 : std::floor((o - 1) * rate + 1e-9);
      // One more output frame: the mixer places an output frame once the track's next one is final.
      // And the foot clean-up holds it until `foot` later output frames are made.
      worst = std::max(worst, needed(o + decoder + smoothing + 1 + foot) - shown);
    }
  }
  return static_cast<int>(std::ceil(worst));
}

std::size_t StreamStylizer::MemoryBytes() const {
  const State& s = *state_;
  // Every window as allocated: a ring, at most a quarter more than it ever held plus 16 slots (frame_window.h).
  std::size_t bytes = sizeof(State) + s.foot_lead.capacity() * sizeof(double);
  for (std::size_t b : {s.pose.Bytes(), s.mirrored_pose.Bytes(), s.decoded.Bytes(), s.decoded_share.Bytes(),
                        s.latent.Bytes(), s.latent_trailing_sum.Bytes(), s.mirror_prefix.Bytes(),
                        s.source_hidden.Bytes(), s.source_decoded.Bytes(), s.x.Bytes(), s.z.Bytes(), s.heading.Bytes(),
                        s.height.Bytes(), s.distance.Bytes(), s.output_at.Bytes(), s.reach.Bytes(), s.gesture.Bytes(),
                        s.standing.Bytes(), s.standing_pose_sum.Bytes(), s.standing_weight_sum.Bytes(), s.mixed_source.Bytes(), s.mixed_height.Bytes(),
                        s.mixed_strength.Bytes(), s.mixed_legs.Bytes(), s.mixed_speed.Bytes(), s.mixed_standing.Bytes()})
    bytes += b;
  for (const Window<double>& w : s.track_at) bytes += w.Bytes();
  for (const State::Layer& layer : s.layers) bytes += layer.mixed.Bytes() + layer.decoder_rows.Bytes();
  // A re-cut bank shares its original's search product (WithPatchFrames): that is counted
  // with the original, where the style cache holds it; one laid out for the copy alone is the stream's.
  for (const auto& b : s.owned_banks)
    bytes += b->MemoryBytes() - (b->search_weights.use_count() > 1 ? b->SearchWeightsBytes() : 0);
  if (s.feet) bytes += s.feet->MemoryBytes() + s.held_source_time.size() * sizeof(double);
  for (const Track& t : s.tracks)
    bytes += sizeof(Track) + t.latent.Bytes() + t.coloured.Bytes() + t.height.Bytes() + t.speed.Bytes() +
             t.standing.Bytes() + t.source_frame.Bytes() + t.patches.Bytes() + t.seams.Bytes() + t.gesture_raw.Bytes();
  return bytes;
}

long StreamStylizer::frames_in() const { return state_->frames_in; }
long StreamStylizer::frames_out() const { return state_->handed_out; }

}  // namespace motionstyle
