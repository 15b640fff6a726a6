// BVH reading and writing.
//
// The reader is a hand-written tokenizer over the whole text with std::from_chars for the
// numbers, so that large captures parse at memory speed; the writer uses std::to_chars,
// whose shortest round-trip form gives every double back exactly. Every rejected input
// gets one "<source>:<line>: expected <what>, got <what>" message so that a user can find
// and fix the offending line.
#include "motionstyle/bvh.h"

#include "motionstyle/durable_file.h"
#include "motionstyle/read_file.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace motionstyle {

std::string_view ChannelName(Channel channel) {
  switch (channel) {
    case Channel::kXposition:
      return "Xposition";
    case Channel::kYposition:
      return "Yposition";
    case Channel::kZposition:
      return "Zposition";
    case Channel::kXrotation:
      return "Xrotation";
    case Channel::kYrotation:
      return "Yrotation";
    case Channel::kZrotation:
      return "Zrotation";
  }
  return "<invalid channel>";  // only for a value cast from outside the enum
}

int Bvh::first_channel(int joint) const {
  int column = 0;
  for (int i = 0; i < joint; ++i) column += static_cast<int>(joints[i].channels.size());
  return column;
}

namespace {

constexpr std::array<Channel, 6> kAllChannels = {Channel::kXposition, Channel::kYposition,
                                                 Channel::kZposition, Channel::kXrotation,
                                                 Channel::kYrotation, Channel::kZrotation};
constexpr int kMaxChannelsPerJoint = static_cast<int>(kAllChannels.size());

// Longest token an error message quotes in full; garbage input can have megabyte tokens.
constexpr std::size_t kMaxQuotedToken = 40;

// Whitespace within a line. '\r' is one so that CRLF files read like LF files.
bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
bool IsSpace(char c) { return IsBlank(c) || c == '\n'; }
bool IsBrace(char c) { return c == '{' || c == '}'; }

// Debian's Abseil has its own string_view type; this is the one place that bridges to it.
absl::string_view Absl(std::string_view text) {
  return absl::string_view(text.data(), text.size());
}

bool OnlySpace(std::string_view text) { return std::all_of(text.begin(), text.end(), IsSpace); }

std::string_view TrimBlanks(std::string_view text) {
  while (!text.empty() && IsBlank(text.front())) text.remove_prefix(1);
  while (!text.empty() && IsBlank(text.back())) text.remove_suffix(1);
  return text;
}

// A token as error messages show it: quoted, control bytes escaped, long tokens cut short.
std::string Quote(std::string_view token) {
  const bool cut = token.size() > kMaxQuotedToken;
  if (cut) token = token.substr(0, kMaxQuotedToken);
  return absl::StrCat("'", absl::CHexEscape(Absl(token)), cut ? "...'" : "'");
}

// The line on which `text` ends, the one an editor shows last. Only errors need it, so
// counting the newlines of the whole text is fine.
std::int64_t LastLine(std::string_view text) {
  std::int64_t lines = std::count(text.begin(), text.end(), '\n');
  if (!text.empty() && text.back() != '\n') ++lines;
  return std::max<std::int64_t>(lines, 1);
}

enum class NumberStatus { kOk, kNotANumber, kOutOfRange, kNotFinite };

// Parses all of `token` as a decimal number. Accepts a leading '+' (printf's "%+f"),
// which std::from_chars alone rejects.
NumberStatus ParseNumber(std::string_view token, double* value) {
  const char* begin = token.data();
  const char* const end = begin + token.size();
  if (end - begin >= 2 && begin[0] == '+' && begin[1] != '-') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, *value);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (ec != std::errc() || ptr != end) return NumberStatus::kNotANumber;
  // from_chars reads "nan" and "inf"; a pose made of them would poison everything after.
  if (!std::isfinite(*value)) return NumberStatus::kNotFinite;
  return NumberStatus::kOk;
}

// What a number must be, worded for "expected <what>" when `status` is not kOk.
const char* ExpectedNumber(NumberStatus status) {
  switch (status) {
    case NumberStatus::kOutOfRange:
      return "a number within double range";
    case NumberStatus::kNotFinite:
      return "a finite number";
    default:
      return "a number";
  }
}

std::optional<Channel> ChannelFromName(std::string_view name) {
  for (Channel channel : kAllChannels) {
    if (ChannelName(channel) == name) return channel;
  }
  return std::nullopt;
}

struct Token {
  std::string_view text;  // empty at the end of the input (or, for NextOnLine, of the line)
  std::int64_t line;
};

// Splits BVH text into whitespace-separated tokens, with '{' and '}' always tokens of their
// own, and knows where lines end: the format is line oriented (OFFSET and CHANNELS take the
// rest of their line, each frame is one line).
class Lexer {
 public:
  explicit Lexer(std::string_view text) : text_(text), pos_(text.data()), end_(pos_ + text.size()) {
    // Windows tools may start the file with a UTF-8 byte order mark.
    if (text.substr(0, 3) == "\xEF\xBB\xBF") pos_ += 3;
  }

  // The next token, on this line or a later one.
  Token Next() {
    while (pos_ != end_ && IsSpace(*pos_)) {
      if (*pos_ == '\n') ++line_;
      ++pos_;
    }
    return Scan();
  }

  // The next token on the current line; empty at the line's end, which is not consumed.
  Token NextOnLine() {
    while (pos_ != end_ && IsBlank(*pos_)) ++pos_;
    return Scan();
  }

  // The rest of the current line, raw; the line end is not consumed.
  std::string_view RestOfLine() {
    const char* start = pos_;
    while (pos_ != end_ && *pos_ != '\n') ++pos_;
    return std::string_view(start, pos_ - start);
  }

  // Steps onto the next line. Precondition: at the end of a line or of the input.
  void SkipLineEnd() {
    if (pos_ != end_) {
      ++pos_;
      ++line_;
    }
  }

  std::int64_t line() const { return line_; }
  // The unread rest of the text. The motion reader takes over from here.
  std::string_view rest() const { return std::string_view(pos_, end_ - pos_); }

 private:
  Token Scan() {
    const char* start = pos_;
    if (pos_ == end_) return Token{{}, LastLine(text_)};
    if (IsBrace(*pos_)) {
      ++pos_;
    } else {
      while (pos_ != end_ && !IsSpace(*pos_) && !IsBrace(*pos_)) ++pos_;
    }
    return Token{std::string_view(start, pos_ - start), line_};
  }

  std::string_view text_;
  const char* pos_;
  const char* end_;
  std::int64_t line_ = 1;
};

// The tokens on the rest of a line: the first N kept, all of them counted, so that a line
// with too many is reported with its real count.
template <std::size_t N>
struct LineTokens {
  std::array<std::string_view, N> first;
  int count = 0;
};

template <std::size_t N>
LineTokens<N> TakeLine(Lexer& lexer) {
  LineTokens<N> tokens;
  for (Token t = lexer.NextOnLine(); !t.text.empty(); t = lexer.NextOnLine()) {
    if (tokens.count < static_cast<int>(N)) tokens.first[tokens.count] = t.text;
    ++tokens.count;
  }
  return tokens;
}

class Parser {
 public:
  Parser(std::string_view text, std::string_view source, const BvhLimits& limits)
      : text_(text), source_(source), limits_(limits), lexer_(text) {}

  absl::StatusOr<Bvh> Parse() {
    if (text_.size() > limits_.max_bytes) {
      return LimitError(
          1, absl::StrCat("at most ", limits_.max_bytes, " bytes of text (BvhLimits::max_bytes)"),
          absl::StrCat(text_.size(), " bytes"));
    }
    if (OnlySpace(text_)) return Error(1, "BVH text starting with 'HIERARCHY'", "empty input");
    if (absl::Status status = ParseHierarchy(); !status.ok()) return status;
    if (absl::Status status = ParseMotion(); !status.ok()) return status;
    return std::move(bvh_);
  }

 private:
  absl::Status Error(std::int64_t line, absl::string_view expected, absl::string_view got) const {
    return absl::InvalidArgumentError(Message(line, expected, got));
  }
  absl::Status LimitError(std::int64_t line, absl::string_view expected,
                          absl::string_view got) const {
    return absl::OutOfRangeError(Message(line, expected, got));
  }
  std::string Message(std::int64_t line, absl::string_view expected, absl::string_view got) const {
    return absl::StrCat(Absl(source_), ":", line, ": expected ", expected, ", got ", got);
  }

  // How an error shows the token it got instead of the expected one.
  std::string Got(const Token& token) const {
    if (!token.text.empty()) return Quote(token.text);
    return lexer_.rest().empty() ? "end of input" : "end of line";
  }

  absl::Status ExpectToken(std::string_view expected, absl::string_view context = "") {
    const Token token = lexer_.Next();
    if (token.text == expected) return absl::OkStatus();
    return Error(token.line, absl::StrCat("'", Absl(expected), "'", context), Got(token));
  }

  absl::Status ExpectLineEnd(absl::string_view after) {
    const Token token = lexer_.NextOnLine();
    if (token.text.empty()) return absl::OkStatus();
    return Error(token.line, absl::StrCat("end of line after ", after), Got(token));
  }

  // Joints and end sites count against max_joints before they are stored.
  absl::Status CountNode(std::int64_t line) {
    if (++nodes_ <= limits_.max_joints) return absl::OkStatus();
    return LimitError(line,
                      absl::StrCat("at most ", limits_.max_joints,
                                   " joints and end sites (BvhLimits::max_joints)"),
                      "more");
  }

  // HIERARCHY, then one ROOT with its joints nested in braces. Nesting is tracked with an
  // explicit stack so that a deeply nested (or hostile) file cannot overflow the call stack.
  absl::Status ParseHierarchy() {
    if (absl::Status status = ExpectToken("HIERARCHY"); !status.ok()) return status;
    Token token = lexer_.Next();
    if (token.text != "ROOT") return Error(token.line, "'ROOT'", Got(token));
    struct Open {
      int joint;
      std::int64_t line;
    };
    std::vector<Open> open;  // joints whose closing '}' is still to come, innermost last
    if (absl::Status status = ParseJoint(token, -1); !status.ok()) return status;
    open.push_back({0, token.line});
    while (!open.empty()) {
      token = lexer_.Next();
      if (token.text == "JOINT") {
        if (absl::Status status = ParseJoint(token, open.back().joint); !status.ok()) return status;
        open.push_back({static_cast<int>(bvh_.joints.size()) - 1, token.line});
      } else if (token.text == "End") {
        if (absl::Status status = ParseEndSite(token, open.back().joint); !status.ok()) {
          return status;
        }
      } else if (token.text == "}") {
        open.pop_back();
      } else if (token.text.empty()) {
        const BvhJoint& joint = bvh_.joints[open.back().joint];
        return Error(token.line,
                     absl::StrCat("'}' closing joint ", Quote(joint.name), " (opened at line ",
                                  open.back().line, ")"),
                     "end of input");
      } else {
        return Error(token.line, "'JOINT', 'End Site' or '}'", Got(token));
      }
    }
    return absl::OkStatus();
  }

  // "ROOT name" or "JOINT name" (`keyword`), '{', OFFSET and CHANNELS: everything of a joint
  // up to its children. The name is the rest of the line, so names with spaces survive.
  absl::Status ParseJoint(const Token& keyword, int parent) {
    if (absl::Status status = CountNode(keyword.line); !status.ok()) return status;
    std::string_view name = TrimBlanks(lexer_.RestOfLine());
    const bool brace_on_name_line = !name.empty() && name.back() == '{';
    if (brace_on_name_line) name = TrimBlanks(name.substr(0, name.size() - 1));
    if (name.empty()) {
      return Error(keyword.line, absl::StrCat("a joint name after '", Absl(keyword.text), "'"),
                   brace_on_name_line ? "'{'" : "end of line");
    }
    if (name.find_first_of("{}") != std::string_view::npos) {
      return Error(keyword.line, "a joint name without braces", Quote(name));
    }
    if (const auto [it, inserted] = joint_lines_.emplace(name, keyword.line); !inserted) {
      return Error(keyword.line, "a unique joint name",
                   absl::StrCat(Quote(name), " again (first defined at line ", it->second, ")"));
    }
    BvhJoint& joint = bvh_.joints.emplace_back();
    joint.name = std::string(name);
    joint.parent = parent;
    if (!brace_on_name_line) {
      const std::string context = absl::StrCat(" after joint ", Quote(name));
      if (absl::Status status = ExpectToken("{", context); !status.ok()) return status;
    }
    if (absl::Status status = ParseOffset(&joint.offset); !status.ok()) return status;
    return ParseChannels(&joint.channels);
  }

  // "End Site { OFFSET x y z }" (`keyword` is "End"), closing joint `joint`.
  absl::Status ParseEndSite(const Token& keyword, int joint) {
    const Token site = lexer_.NextOnLine();
    if (site.text != "Site") return Error(site.line, "'Site' after 'End'", Got(site));
    BvhJoint& parent = bvh_.joints[joint];
    if (parent.has_end_site) {
      return Error(
          keyword.line,
          absl::StrCat("one End Site per joint (joint ", Quote(parent.name), " has one already)"),
          "a second 'End Site'");
    }
    if (absl::Status status = CountNode(keyword.line); !status.ok()) return status;
    if (absl::Status status = ExpectToken("{", " after 'End Site'"); !status.ok()) return status;
    if (absl::Status status = ParseOffset(&parent.end_site_offset); !status.ok()) return status;
    const std::string context = absl::StrCat(" closing the End Site of line ", keyword.line);
    if (absl::Status status = ExpectToken("}", context); !status.ok()) return status;
    parent.has_end_site = true;
    return absl::OkStatus();
  }

  // "OFFSET x y z" on one line.
  absl::Status ParseOffset(Eigen::Vector3d* offset) {
    if (absl::Status status = ExpectToken("OFFSET"); !status.ok()) return status;
    const std::int64_t line = lexer_.line();
    const LineTokens<3> numbers = TakeLine<3>(lexer_);
    if (numbers.count != 3) {
      return Error(line, "3 numbers after 'OFFSET'", absl::StrCat(numbers.count));
    }
    for (int i = 0; i < 3; ++i) {
      if (NumberStatus status = ParseNumber(numbers.first[i], &(*offset)[i]);
          status != NumberStatus::kOk) {
        return Error(line, absl::StrCat(ExpectedNumber(status), " in OFFSET"),
                     Quote(numbers.first[i]));
      }
    }
    return absl::OkStatus();
  }

  // "CHANNELS n name..." on one line: n from 0 to 6, then exactly n distinct channel names.
  absl::Status ParseChannels(std::vector<Channel>* channels) {
    if (absl::Status status = ExpectToken("CHANNELS"); !status.ok()) return status;
    const Token count_token = lexer_.NextOnLine();
    const std::string_view count_text = count_token.text;
    int count = -1;
    const auto [ptr, ec] =
        std::from_chars(count_text.data(), count_text.data() + count_text.size(), count);
    if (ec != std::errc() || ptr != count_text.data() + count_text.size() || count < 0 ||
        count > kMaxChannelsPerJoint) {
      return Error(
          count_token.line,
          absl::StrCat("a channel count from 0 to ", kMaxChannelsPerJoint, " after 'CHANNELS'"),
          Got(count_token));
    }
    const LineTokens<kMaxChannelsPerJoint> names = TakeLine<kMaxChannelsPerJoint>(lexer_);
    if (names.count != count) {
      return Error(count_token.line,
                   absl::StrCat(count, " channel names after 'CHANNELS ", count, "'"),
                   absl::StrCat(names.count));
    }
    for (int i = 0; i < count; ++i) {
      const std::optional<Channel> channel = ChannelFromName(names.first[i]);
      if (!channel) {
        return Error(count_token.line,
                     "a channel name (Xposition, Yposition, Zposition, Xrotation, Yrotation "
                     "or Zrotation)",
                     Quote(names.first[i]));
      }
      if (std::find(channels->begin(), channels->end(), *channel) != channels->end()) {
        return Error(count_token.line, "each channel at most once per joint",
                     absl::StrCat(Quote(names.first[i]), " twice"));
      }
      channels->push_back(*channel);
    }
    return absl::OkStatus();
  }

  // MOTION, "Frames: n", "Frame Time: t", then the frames.
  absl::Status ParseMotion() {
    const Token motion = lexer_.Next();
    if (motion.text != "MOTION") {
      if (motion.text == "ROOT") {
        return Error(motion.line, "'MOTION' after the root joint (one skeleton per file)",
                     "a second 'ROOT'");
      }
      if (motion.text == "}") {
        return Error(motion.line, "'MOTION' after the root joint's closing '}'", "an extra '}'");
      }
      return Error(motion.line, "'MOTION' after the hierarchy", Got(motion));
    }
    int channels = 0;
    for (const BvhJoint& joint : bvh_.joints) channels += static_cast<int>(joint.channels.size());
    if (channels == 0) return Error(motion.line, "at least one channel in the hierarchy", "none");

    const Token frames_keyword = lexer_.Next();
    if (frames_keyword.text != "Frames:") {
      return Error(frames_keyword.line, "'Frames:'", Got(frames_keyword));
    }
    int frames = 0;
    if (absl::Status status = ParseFrameCount(&frames); !status.ok()) return status;
    if (absl::Status status = ExpectLineEnd("the frame count"); !status.ok()) return status;

    const Token frame = lexer_.Next();
    const Token time = lexer_.NextOnLine();
    if (frame.text != "Frame" || time.text != "Time:") {
      return Error(frame.line, "'Frame Time:'", Got(frame.text != "Frame" ? frame : time));
    }
    if (absl::Status status = ParseFrameTime(); !status.ok()) return status;
    if (absl::Status status = ExpectLineEnd("the frame time"); !status.ok()) return status;
    lexer_.SkipLineEnd();
    return ParseFrames(frames, channels, frames_keyword.line);
  }

  // The n of "Frames: n": a non-negative integer within max_frames.
  absl::Status ParseFrameCount(int* frames) {
    const Token token = lexer_.NextOnLine();
    const std::string_view text = token.text;
    if (text.empty()) return Error(token.line, "a frame count after 'Frames:'", Got(token));
    if (text.front() == '-') {
      return Error(token.line, "a non-negative frame count after 'Frames:'", Quote(text));
    }
    const char* const end = text.data() + text.size();
    std::uint64_t count = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), end, count);
    const bool too_large = ec == std::errc::result_out_of_range;
    if (ptr != end || (ec != std::errc() && !too_large)) {
      return Error(token.line, "an integer frame count after 'Frames:'", Quote(text));
    }
    if (too_large || count > static_cast<std::uint64_t>(std::max(limits_.max_frames, 0))) {
      return LimitError(
          token.line,
          absl::StrCat("at most ", limits_.max_frames, " frames (BvhLimits::max_frames)"),
          Quote(text));
    }
    *frames = static_cast<int>(count);
    return absl::OkStatus();
  }

  // The t of "Frame Time: t": seconds per frame, finite and > 0.
  absl::Status ParseFrameTime() {
    const Token token = lexer_.NextOnLine();
    if (token.text.empty())
      return Error(token.line, "a frame time after 'Frame Time:'", Got(token));
    const NumberStatus status = ParseNumber(token.text, &bvh_.frame_time);
    if (status != NumberStatus::kOk) {
      return Error(token.line, absl::StrCat(ExpectedNumber(status), " after 'Frame Time:'"),
                   Quote(token.text));
    }
    if (bvh_.frame_time <= 0) return Error(token.line, "a Frame Time > 0", Quote(token.text));
    return absl::OkStatus();
  }

  // The hot loop: `frames` lines of `channels` numbers each, then nothing but whitespace.
  absl::Status ParseFrames(int frames, int channels, std::int64_t frames_line) {
    const std::string_view motion = lexer_.rest();
    const char* p = motion.data();
    const char* const end = p + motion.size();
    std::int64_t line = lexer_.line();

    // Each value takes at least two bytes ("0 " or "0\n"), so k whole frames need at least
    // 2 * channels * k - 1 bytes. Allocating at most one row more than the text could hold
    // keeps a lying "Frames:" from reserving memory the input does not back, and still gives
    // the (necessarily failing) partial frame after the last possible one a row to fill.
    const std::size_t whole_frames_possible =
        (motion.size() + 1) / (2 * static_cast<std::size_t>(channels));
    const std::size_t rows = std::min(static_cast<std::size_t>(frames), whole_frames_possible + 1);
    bvh_.motion.resize(static_cast<Eigen::Index>(rows), channels);

    for (int frame = 0; frame < frames; ++frame, ++line) {
      double* row = bvh_.motion.data() + static_cast<std::size_t>(frame) * channels;
      int count = 0;
      while (true) {
        while (p != end && IsBlank(*p)) ++p;
        if (p == end || *p == '\n') break;
        const char* start = p;
        while (p != end && !IsSpace(*p)) ++p;
        if (count == channels) return TooManyValues(line, frame, channels, p, end);
        const std::string_view token(start, p - start);
        if (NumberStatus status = ParseNumber(token, &row[count]); status != NumberStatus::kOk) {
          return Error(line,
                       absl::StrCat(ExpectedNumber(status), " (frame ", frame + 1, ", value ",
                                    count + 1, ")"),
                       Quote(token));
        }
        ++count;
      }
      if (count != channels) {
        if (count == 0 && OnlySpace(std::string_view(p, end - p))) {
          return Error(LastLine(text_),
                       absl::StrCat(frames, " frames as 'Frames:' on line ", frames_line, " says"),
                       absl::StrCat(frame, " (is the file truncated?)"));
        }
        return Error(line, absl::StrCat(channels, " values in frame ", frame + 1),
                     absl::StrCat(count));
      }
      if (p != end) ++p;  // the '\n'
    }
    return ExpectEndAfterFrames(p, end, line, frames, frames_line, channels);
  }

  // Error for a frame line with more than `channels` values; `p` is past the first extra one.
  absl::Status TooManyValues(std::int64_t line, int frame, int channels, const char* p,
                             const char* end) const {
    std::int64_t count = channels + 1;
    while (p != end && *p != '\n') {
      while (p != end && IsBlank(*p)) ++p;
      if (p == end || *p == '\n') break;
      ++count;
      while (p != end && !IsSpace(*p)) ++p;
    }
    return Error(line, absl::StrCat(channels, " values in frame ", frame + 1), absl::StrCat(count));
  }

  // After the last frame only whitespace (blank lines) may follow, or whole frames past the
  // announced count (an exporter's off-by-one): those are ignored with a warning.
  absl::Status ExpectEndAfterFrames(const char* p, const char* end, std::int64_t line, int frames,
                                    std::int64_t frames_line, int channels) {
    for (; p != end && IsSpace(*p); ++p) {
      if (*p == '\n') ++line;
    }
    if (p == end) return absl::OkStatus();
    const char* token_end = std::find_if(p, end, IsSpace);
    const absl::Status extra =
        Error(line,
              absl::StrCat("end of input after the ", frames, " frames that 'Frames:' on line ",
                           frames_line, " announces"),
              absl::StrCat("more motion data ", Quote(std::string_view(p, token_end - p))));
    int extra_frames = 0;
    for (const char* q = p; q != end;) {
      int count = 0;
      while (true) {
        while (q != end && IsBlank(*q)) ++q;
        if (q == end || *q == '\n') break;
        const char* start = q;
        while (q != end && !IsSpace(*q)) ++q;
        double value;
        if (ParseNumber(std::string_view(start, q - start), &value) != NumberStatus::kOk) return extra;
        ++count;
      }
      if (count != 0 && count != channels) return extra;
      extra_frames += count != 0;
      if (q != end) ++q;
    }
    bvh_.warnings.push_back(absl::StrCat(absl::string_view(source_.data(), source_.size()), ":", line, ": 'Frames:' on line ", frames_line, " announces ", frames,
                                         " frames but ", extra_frames, extra_frames == 1 ? " more motion line follows" : " more motion lines follow",
                                         "; read the ", frames,
                                         " announced frames and ignored the rest"));
    return absl::OkStatus();
  }

  std::string_view text_;
  std::string_view source_;
  const BvhLimits& limits_;
  Lexer lexer_;
  Bvh bvh_;
  int nodes_ = 0;  // joints and end sites so far, against limits_.max_joints
  // Where each joint name was defined; the views point into text_, which outlives the parse.
  std::unordered_map<std::string_view, std::int64_t> joint_lines_;
};

// ---- Writing -------------------------------------------------------------------------------

// Shortest text that reads back as exactly `value`.
void AppendNumber(double value, std::string* out) {
  char buffer[32];  // the longest double, "-2.2250738585072014e-308", has 24 characters
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out->append(buffer, result.ptr);
}

void AppendOffset(const Eigen::Vector3d& offset, int depth, std::string* out) {
  out->append(depth, '\t');
  out->append("OFFSET");
  for (int i = 0; i < 3; ++i) {
    out->push_back(' ');
    AppendNumber(offset[i], out);
  }
  out->push_back('\n');
}

// Everything of joint `joint` up to its children; the joint is left open.
void AppendJointHead(const BvhJoint& joint, int depth, std::string* out) {
  out->append(depth, '\t');
  absl::StrAppend(out, joint.parent < 0 ? "ROOT " : "JOINT ", joint.name, "\n");
  out->append(depth, '\t');
  out->append("{\n");
  AppendOffset(joint.offset, depth + 1, out);
  out->append(depth + 1, '\t');
  absl::StrAppend(out, "CHANNELS ", joint.channels.size());
  for (Channel channel : joint.channels) absl::StrAppend(out, " ", Absl(ChannelName(channel)));
  out->push_back('\n');
}

// The end site, if any, and the closing brace of a joint opened at `depth`.
void AppendJointTail(const BvhJoint& joint, int depth, std::string* out) {
  if (joint.has_end_site) {
    out->append(depth + 1, '\t');
    out->append("End Site\n");
    out->append(depth + 1, '\t');
    out->append("{\n");
    AppendOffset(joint.end_site_offset, depth + 2, out);
    out->append(depth + 1, '\t');
    out->append("}\n");
  }
  out->append(depth, '\t');
  out->append("}\n");
}

// Joints are stored depth first, so a joint's parent is always on the stack of open joints:
// the joints above it on the stack are finished and get closed first.
void AppendHierarchy(const Bvh& bvh, std::string* out) {
  out->append("HIERARCHY\n");
  std::vector<int> open;
  const auto close_innermost = [&] {
    AppendJointTail(bvh.joints[open.back()], static_cast<int>(open.size()) - 1, out);
    open.pop_back();
  };
  for (int i = 0; i < static_cast<int>(bvh.joints.size()); ++i) {
    while (!open.empty() && open.back() != bvh.joints[i].parent) close_innermost();
    AppendJointHead(bvh.joints[i], static_cast<int>(open.size()), out);
    open.push_back(i);
  }
  while (!open.empty()) close_innermost();
}

void AppendMotion(const Bvh& bvh, std::string* out) {
  absl::StrAppend(out, "MOTION\nFrames:\t", bvh.num_frames(), "\nFrame Time:\t");
  AppendNumber(bvh.frame_time, out);
  out->push_back('\n');
  for (Eigen::Index frame = 0; frame < bvh.motion.rows(); ++frame) {
    for (Eigen::Index column = 0; column < bvh.motion.cols(); ++column) {
      if (column > 0) out->push_back(' ');
      AppendNumber(bvh.motion(frame, column), out);
    }
    out->push_back('\n');
  }
}

}  // namespace

absl::StatusOr<Bvh> ParseBvh(std::string_view text, std::string_view source_name,
                             const BvhLimits& limits) {
  return Parser(text, source_name, limits).Parse();
}

absl::StatusOr<Bvh> ReadBvhFile(const std::string& path, const BvhLimits& limits) {
  absl::StatusOr<std::string> text = ReadWholeFile(path, limits.max_bytes, "BvhLimits::max_bytes");
  if (!text.ok()) return text.status();
  return ParseBvh(*text, path, limits);
}

std::string FormatBvh(const Bvh& bvh) {
  std::string out;
  // About 10 characters a value, as in exported files; a guess only saves reallocations.
  out.reserve(4096 + static_cast<std::size_t>(bvh.motion.size()) * 10);
  AppendHierarchy(bvh, &out);
  AppendMotion(bvh, &out);
  return out;
}

absl::Status WriteBvhFile(const Bvh& bvh, const std::string& path) {
  return WriteFileDurably(path, FormatBvh(bvh));
}

}  // namespace motionstyle
