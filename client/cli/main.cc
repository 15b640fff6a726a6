// motionstyle-client: the command line over motionstyle::Client. See --help.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "absl/strings/str_format.h"
#include "args.h"
#include "loadtest.h"
#include "motionstyle/bvh.h"
#include "motionstyle/channel_frames.h"
#include "motionstyle/durable_file.h"
#include "motionstyle/client.h"
#include "motionstyle/clip.h"
#include "motionstyle/latency_stats.h"
#include "motionstyle/time_map.h"
#include "rig_flags.h"
#include "style_flags.h"

namespace ms = motionstyle;

namespace {

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "motionstyle-client: %s: %s\n", absl::StatusCodeToString(status.code()).c_str(),
               std::string(status.message()).c_str());
  return 1;
}

// --frame-format: the wire's values, BVH channels or translations and quaternions
// (frame_format.h), by FrameFormatName.
void AddFrameFormatOption(CLI::App* cmd, std::string* name) {
  cmd->add_option("--frame-format", *name,
                  "the frames' values on the wire: channels (BVH Euler channels) or quaternions (each joint's "
                  "translation where it has position channels and rotation as x y z w; the server converts no "
                  "Euler angles, so a frame costs it less)")
      ->check(CLI::IsMember({ms::FrameFormatName(ms::FrameFormat::kChannels),
                             ms::FrameFormatName(ms::FrameFormat::kQuaternions)}))
      ->capture_default_str();
}
ms::FrameFormat FrameFormatNamed(const std::string& name) {
  return name == ms::FrameFormatName(ms::FrameFormat::kQuaternions) ? ms::FrameFormat::kQuaternions
                                                                     : ms::FrameFormat::kChannels;
}

struct StylizeArgs {
  std::vector<std::string> styles, parts, parts_to, stances;
  std::string weights, in, out, transition_to, at = "0", over = "1s", max_warp = "0", time_map;
  std::string parts_at = "0", parts_over = "1s";
  std::optional<double> strength;
  bool realtime = false, rigid = false, low_latency = false, no_feet = false, no_gestures = false, no_standing = false;
  ms::cli::RigArgs rig;  // --map, --units, --up: how the server finds the roles of a rig that is not the model's
  std::string frame_format = ms::FrameFormatName(ms::FrameFormat::kChannels);
};

void AddStreamOptions(CLI::App* cmd, StylizeArgs* a) {
  cmd->add_option("--in", a->in, "source clip (BVH) on any humanoid rig")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "output BVH, in the input's hierarchy and channels")->required();
  cmd->add_option("--time-map", a->time_map,
                  "also write output frame -> input time (CSV, as motionstyle stylize --time-map; render reads it)");
  cmd->add_flag("--realtime", a->realtime, "send one frame per message at the frame rate, as a game would");
  cmd->add_option("--strength", a->strength, "style strength in [0, 1] (default 1)")->check(CLI::Range(0.0, 1.0));
  cmd->add_flag("--rigid", a->rigid, "no elastic stretching (keeps the source's timing)");
  cmd->add_flag("--low-latency", a->low_latency, "the server's low-latency mode (smaller lookahead)");
  cmd->add_flag("--no-clean-feet", a->no_feet, "no foot-contact clean-up on the server (smaller lookahead, feet slide)");
  cmd->add_flag("--no-keep-gestures", a->no_gestures,
                "let the style take the arms everywhere (by default a wave or a raise the style clip has "
                "nothing like keeps the input's arm and timing)");
  cmd->add_flag("--no-keep-standing", a->no_standing,
                "let the style's legs step everywhere (by default where the input stands, its feet not "
                "stepping, the pelvis and legs keep the input's motion with the style's stance)");
  cmd->add_option("--max-warp", a->max_warp, "cap on accumulated elastic drift, e.g. 2s (0: server default)");
  cmd->add_option("--parts", a->parts,
                  "body parts of each --style, in order (e.g. lower-body, upper-body, legs, arms, left-arm, "
                  "spine-and-head, or joint names, comma-separated); the rest of the body keeps the input's motion");
  ms::cli::AddStanceOption(cmd, &a->stances);
  cmd->add_option("--parts-to", a->parts_to,
                  "new body parts of each style, in order, ramped live from --parts-at over --parts-over "
                  "(e.g. --parts upper-body --parts-to whole-body); styles without --parts start as whole-body");
  cmd->add_option("--parts-at", a->parts_at, "start of the --parts-to ramp in input seconds (e.g. 2s)");
  cmd->add_option("--parts-over", a->parts_over, "duration of the --parts-to ramp (e.g. 1.5s)");
  ms::cli::AddRigOptions(cmd, &a->rig);
  AddFrameFormatOption(cmd, &a->frame_format);
}

int RunStylize(ms::Client& client, const StylizeArgs& a, const std::vector<double>& weights) {
  auto input = ms::ReadBvhFile(a.in);
  if (!input.ok()) return Fail(input.status());
  if (absl::Status s = ms::cli::CheckOnePerStyle("--parts", a.parts.size(), a.styles.size()); !s.ok()) return Fail(s);
  const auto stances = ms::cli::ParseStances(a.stances, a.styles.size());
  if (!stances.ok()) return Fail(stances.status());
  std::vector<ms::StyleRef> styles;
  for (std::size_t i = 0; i < a.styles.size(); ++i)
    styles.push_back({a.styles[i], weights.empty() ? 1 : weights[i], a.parts.empty() ? "" : a.parts[i], (*stances)[i]});
  ms::StylizeClipOptions options;
  options.strength = a.strength;
  options.rigid = a.rigid;
  options.low_latency = a.low_latency;
  options.clean_up_feet = !a.no_feet;
  options.keep_gestures = !a.no_gestures;
  options.keep_standing = !a.no_standing;
  options.realtime = a.realtime;
  options.frame_format = FrameFormatNamed(a.frame_format);
  auto rig = ms::cli::ReadRigOptions(a.rig);
  if (!rig.ok()) return Fail(rig.status());
  options.input_rig = *std::move(rig);
  auto warp = ms::cli::ParseSeconds(a.max_warp);
  if (!warp.ok()) return Fail(warp.status());
  options.max_warp_seconds = *warp;
  // A live change's start and ramp, both durations ("2s", "1.5s").
  auto ramp = [](const std::string& at_text, const std::string& over_text, double* at, double* over) {
    auto parsed_at = ms::cli::ParseSeconds(at_text);
    if (!parsed_at.ok()) return parsed_at.status();
    auto parsed_over = ms::cli::ParseSeconds(over_text);
    if (!parsed_over.ok()) return parsed_over.status();
    *at = *parsed_at;
    *over = *parsed_over;
    return absl::OkStatus();
  };
  if (!a.parts_to.empty()) {
    options.parts_to = a.parts_to;
    if (absl::Status s = ramp(a.parts_at, a.parts_over, &options.parts_at, &options.parts_over); !s.ok()) return Fail(s);
  }
  if (!a.transition_to.empty()) {
    options.transition_to = a.transition_to;
    if (absl::Status s = ramp(a.at, a.over, &options.transition_at, &options.transition_over); !s.ok()) return Fail(s);
  }
  auto result = client.StylizeClip(styles, *input, options);
  if (!result.ok()) return Fail(result.status());
  absl::Status written = ms::WriteBvhFile(result->output, a.out);
  if (!written.ok()) return Fail(written);
  if (!a.time_map.empty()) {
    written = ms::WriteFileDurably(a.time_map, ms::TimeMapCsv(result->source_times, 1 / result->output.frame_time));
    if (!written.ok()) return Fail(written);
  }
  std::vector<double> latency = result->latency_ms;
  ms::LatencySummary s = ms::Summarize(latency);
  std::printf("%s: %d frames in, %d frames out (lookahead %d frames%s)\n", a.out.c_str(), input->num_frames(),
              result->output.num_frames(), result->lookahead_frames,
              result->retried ? "; styles re-registered after NOT_FOUND" : "");
  std::printf("per-frame latency beyond the lookahead: p50 %.2f ms, p99 %.2f ms, max %.2f ms\n", s.p50_ms, s.p99_ms,
              s.max_ms);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "motionstyle-client: talks to a motionstyle-server (gRPC, proto/motionstyle/v1).\n"
      "A style is a registered id (sty_...) or a BVH file, which is registered first."};
  app.require_subcommand(1);
  std::string server = "localhost:50051", tls_ca, token, lb;
  double deadline = 0;
  app.add_option("--server", server, "HOST:PORT or a gRPC target such as dns:///name:50051 or unix:/run/motionstyle.sock")
      ->envname("MOTIONSTYLE_SERVER")
      ->capture_default_str();
  app.add_option("--tls-ca", tls_ca, "PEM root certificate: connect with TLS")->check(CLI::ExistingFile);
  app.add_option("--token", token, "bearer token sent with every call")->envname("MOTIONSTYLE_TOKEN");
  app.add_option("--deadline", deadline, "deadline of every call in seconds (0: none; health: 5 s)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--lb", lb, "load-balancing policy, e.g. round_robin (with a dns:/// target)");

  auto* info = app.add_subcommand("info", "the server's model: skeleton, frame rate, lookahead, limits");
  bool info_json = false;
  info->add_flag("--json", info_json, "print the ModelInfo as JSON");
  auto* health = app.add_subcommand("health", "grpc.health.v1 Check: exit 0 when SERVING, 1 otherwise");
  auto* reg = app.add_subcommand("register", "register a style clip and print its id");
  std::string reg_file, reg_name;
  ms::cli::RigArgs reg_rig;
  reg->add_option("FILE", reg_file, "style clip (BVH) on any humanoid rig")->required()->check(CLI::ExistingFile);
  reg->add_option("--name", reg_name, "a name for people (default: the file's stem)");
  ms::cli::AddRigOptions(reg, &reg_rig);
  auto* styles = app.add_subcommand("styles", "list the registered styles");
  auto* del = app.add_subcommand("delete", "delete a registered style");
  std::string del_id;
  del->add_option("ID", del_id, "style id")->required();

  StylizeArgs st;
  auto* stylize = app.add_subcommand("stylize", "stream a clip through one style and write the result");
  stylize->add_option("--style", st.styles, "style id or BVH file")->required()->expected(1);
  AddStreamOptions(stylize, &st);
  stylize->add_option("--transition-to", st.transition_to, "style id or BVH file to move to mid-clip");
  stylize->add_option("--at", st.at, "transition start in input seconds (e.g. 2s)");
  stylize->add_option("--over", st.over, "transition duration (e.g. 1.5s)");

  StylizeArgs bl;
  auto* blend = app.add_subcommand("blend", "stream a clip through a weighted blend of styles");
  blend->add_option("--style", bl.styles, "style id or BVH file (repeat)")->required();
  blend->add_option("--weights", bl.weights, "one weight per --style, e.g. 0.7,0.3")->required();
  AddStreamOptions(blend, &bl);

  auto* load = app.add_subcommand("loadtest",
                                  "N concurrent streams, each sending the input clip in a loop; prints a table "
                                  "and JSON.\nThe input is --in, or else the first --styles file.");
  int streams = 1, fpm = 8;
  double duration = 10, ramp = 1;
  bool realtime = false, rigid = false, low_latency = false, no_feet = false;
  std::string style_list, load_in, json_file;
  load->add_option("--streams", streams, "concurrent streams")->capture_default_str()->check(CLI::PositiveNumber);
  load->add_option("--duration", duration, "seconds")->capture_default_str()->check(CLI::PositiveNumber);
  load->add_option("--ramp", ramp,
                   "seconds over which the streams start, evenly spaced (independent clients are not in step; 0: "
                   "all at once, in lockstep)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  load->add_flag("--realtime", realtime, "one frame per message at the model's frame rate (else as fast as possible)");
  load->add_option("--frames-per-message", fpm, "frames per message when not --realtime")->capture_default_str()->check(CLI::PositiveNumber);
  load->add_option("--styles", style_list, "style ids or BVH files, comma-separated; stream i uses style i mod k")
      ->required();
  load->add_option("--in", load_in, "source clip (BVH); default: the first --styles file")->check(CLI::ExistingFile);
  load->add_option("--json", json_file, "also write the JSON report to FILE");
  load->add_flag("--rigid", rigid, "no elastic stretching");
  load->add_flag("--low-latency", low_latency, "the server's low-latency mode");
  load->add_flag("--no-clean-feet", no_feet, "no foot-contact clean-up on the server");
  std::string load_format = ms::FrameFormatName(ms::FrameFormat::kChannels);
  AddFrameFormatOption(load, &load_format);
  std::string server_metrics;
  load->add_option("--server-metrics", server_metrics,
                   "the server's --metrics HOST:PORT: also report its CPU per stylised frame and the cores it "
                   "kept busy (process_cpu_seconds_total), apart from this client's");

  CLI11_PARSE(app, argc, argv);

  if (!ms::cli::LooksLikeTarget(server)) {
    std::fprintf(stderr, "motionstyle-client: --server '%s' is not HOST:PORT or a gRPC target\n", server.c_str());
    return 2;
  }
  ms::ClientOptions options;
  options.tls_root_cert_file = tls_ca;
  options.bearer_token = token;
  options.deadline_seconds = deadline;
  options.load_balancing_policy = lb;
  if (health->parsed() && deadline == 0) options.deadline_seconds = 5;  // a health check must not hang
  auto connected = ms::Client::Connect(server, options);
  if (!connected.ok()) return Fail(connected.status());
  ms::Client& client = **connected;

  if (info->parsed()) {
    auto m = client.ModelInfo();
    if (!m.ok()) return Fail(m.status());
    if (info_json) {
      std::string text;
      // The protobuf JSON printer would pull in more of protobuf; the summary fields suffice.
      nlohmann::json j = {{"model_id", m->model_id()},
                          {"frame_rate", m->frame_rate()},
                          {"joints", m->skeleton().joints_size()},
                          {"channels_per_frame", m->channels_per_frame()},
                          {"lookahead_frames", m->lookahead_frames()},
                          {"low_latency_lookahead_frames", m->low_latency_lookahead_frames()},
                          {"limits",
                           {{"max_frames_per_message", m->limits().max_frames_per_message()},
                            {"max_message_bytes", m->limits().max_message_bytes()},
                            {"max_stream_frames", m->limits().max_stream_frames()},
                            {"max_concurrent_streams", m->limits().max_concurrent_streams()},
                            {"max_style_frames", m->limits().max_style_frames()},
                            {"min_style_frames", m->limits().min_style_frames()}}}};
      for (const auto& [k, v] : m->provenance()) j["provenance"][k] = v;
      j["roles"] = std::vector<std::string>(m->roles().begin(), m->roles().end());
      j["rig_conventions"] = std::vector<std::string>(m->rig_conventions().begin(), m->rig_conventions().end());
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    std::printf("model          %s\nframe rate     %g frames/s\nskeleton       %d joints, %d channels per frame\n",
                m->model_id().c_str(), m->frame_rate(), m->skeleton().joints_size(), m->channels_per_frame());
    std::printf("lookahead      %d frames (%.0f ms), low-latency %d frames (%.0f ms)\n", m->lookahead_frames(),
                m->lookahead_frames() * 1000 / m->frame_rate(), m->low_latency_lookahead_frames(),
                m->low_latency_lookahead_frames() * 1000 / m->frame_rate());
    const auto& l = m->limits();
    std::printf("limits         %d frames/message, %d bytes/message, %lld frames/stream, %d streams, style "
                "%d..%d frames\n",
                l.max_frames_per_message(), l.max_message_bytes(), static_cast<long long>(l.max_stream_frames()),
                l.max_concurrent_streams(), l.min_style_frames(), l.max_style_frames());
    const auto join = [](const auto& list) {
      std::string out;
      for (const std::string& item : list) out += (out.empty() ? "" : " ") + item;
      return out;
    };
    std::printf("rigs           any humanoid rig; conventions: %s\n", join(m->rig_conventions()).c_str());
    std::printf("roles          %s\n", join(m->roles()).c_str());
    for (const auto& [k, v] : m->provenance()) std::printf("provenance     %s: %s\n", k.c_str(), v.c_str());
    return 0;
  }
  if (health->parsed()) {
    auto status = client.Health();
    if (!status.ok()) return Fail(status.status());
    std::printf("%s\n", grpc::health::v1::HealthCheckResponse::ServingStatus_Name(*status).c_str());
    return *status == grpc::health::v1::HealthCheckResponse::SERVING ? 0 : 1;
  }
  if (reg->parsed()) {
    auto rig = ms::cli::ReadRigOptions(reg_rig);
    if (!rig.ok()) return Fail(rig.status());
    auto style = client.RegisterStyleFile(reg_file, reg_name, *rig);
    if (!style.ok()) return Fail(style.status());
    std::printf("%s\t%s\t%d frames\t%.3f steps/s\n", style->style_id().c_str(), style->name().c_str(),
                style->frames(), style->cadence());
    return 0;
  }
  if (styles->parsed()) {
    auto list = client.ListStyles();
    if (!list.ok()) return Fail(list.status());
    std::printf("%-20s %-32s %8s %9s %12s\n", "id", "name", "frames", "steps/s", "bytes");
    for (const auto& s : *list) {
      std::printf("%-20s %-32s %8d %9.3f %12lld\n", s.style_id().c_str(), s.name().c_str(), s.frames(), s.cadence(),
                  static_cast<long long>(s.memory_bytes()));
    }
    return 0;
  }
  if (del->parsed()) {
    auto deleted = client.DeleteStyle(del_id);
    if (!deleted.ok()) return Fail(deleted.status());
    std::printf("%s\n", *deleted ? "deleted" : "no such style");
    return 0;
  }
  if (stylize->parsed()) return RunStylize(client, st, {});
  if (blend->parsed()) {
    if (bl.styles.size() < 2) {
      std::fprintf(stderr, "motionstyle-client: blend needs at least two --style\n");
      return 2;
    }
    auto weights = ms::cli::ParseWeights(bl.weights, static_cast<int>(bl.styles.size()));
    if (!weights.ok()) return Fail(weights.status());
    return RunStylize(client, bl, *weights);
  }
  if (load->parsed()) {
    std::vector<std::string> refs = ms::cli::SplitList(style_list);
    if (refs.empty()) {
      std::fprintf(stderr, "motionstyle-client: --styles is empty\n");
      return 2;
    }
    if (load_in.empty()) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(refs[0], ec)) {
        std::fprintf(stderr, "motionstyle-client: loadtest needs --in S.bvh, or a BVH file as the first --styles\n");
        return 2;
      }
      load_in = refs[0];
    }
    auto model = client.CachedModelInfo();
    if (!model.ok()) return Fail(model.status());
    auto input = ms::ReadBvhFile(load_in);
    if (!input.ok()) return Fail(input.status());
    const double fps = model->frame_rate();
    ms::Bvh clip = *input;
    if (!ms::SameFrameRate(1 / input->frame_time, fps)) {
      auto c = ms::ClipFromBvh(*input);
      if (!c.ok()) return Fail(c.status());
      auto b = ms::BvhFromClip(ms::Resample(*c, fps), *input);
      if (!b.ok()) return Fail(b.status());
      clip = std::move(*b);
    }
    ms::cli::LoadTestOptions lt;
    lt.streams = streams;
    lt.duration_seconds = duration;
    lt.ramp_seconds = ramp;
    lt.realtime = realtime;
    lt.frames_per_message = fpm;
    lt.server_metrics = server_metrics;
    for (const std::string& ref : refs) {
      auto id = client.ResolveStyle(ref);
      if (!id.ok()) return Fail(id.status());
      lt.style_ids.push_back(*id);
    }
    lt.config.set_rigid(rigid);
    lt.config.set_low_latency(low_latency);
    lt.config.set_no_foot_cleanup(no_feet);
    lt.config.set_frame_format(ms::FrameFormatToProto(FrameFormatNamed(load_format)));
    if (!ms::SameChannelLayout(model->skeleton(), clip)) *lt.config.mutable_input_skeleton() = ms::SkeletonProtoFromBvh(clip);
    auto ran = ms::cli::RunLoadTest(client, clip, fps, lt);
    if (!ran.ok()) return Fail(ran.status());
    const ms::cli::LoadTestReport& report = *ran;
    nlohmann::json j = ms::cli::ReportToJson(report);
    std::cout << ms::cli::FormatReport(report) << j.dump() << "\n";
    if (!json_file.empty()) {
      if (absl::Status s = ms::WriteFileDurably(json_file, j.dump(2) + "\n"); !s.ok()) return Fail(s);
    }
    return report.errors.empty() ? 0 : 1;
  }
  return 2;
}
