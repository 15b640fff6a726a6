// A Stylize stream on gRPC's callback API: none of the caller's threads blocks on it, so one
// thread can drive many streams (a game loop, a load generator). Requests are queued and
// sent one at a time in order; responses and the final status arrive on gRPC's threads.
//
//   auto stream = client->StartAsyncStream(config, {
//       [](const v1::StylizeResponse& r) { /* output frames */ },
//       [](const absl::Status& s) { /* the end */ }});
//   stream->Write(frames_request);   // from any thread
//   stream->WritesDone();            // half-close: the server flushes the tail
//
// Callbacks must not block (they run on gRPC's threads) and must not destroy the stream or
// its Client. on_done is called exactly once, after the last on_response. Until then the
// stream keeps itself alive, so the caller may drop its pointer early, and the Client too:
// ~Client cancels the streams it started that are still running and waits until each has
// returned from on_done and let go of its call.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

#include <grpcpp/grpcpp.h>

#include "absl/status/status.h"
#include "motionstyle/v1/style_service.grpc.pb.h"

namespace motionstyle {

class AsyncStreamSet;

class AsyncStylizeStream : public grpc::ClientBidiReactor<v1::StylizeRequest, v1::StylizeResponse> {
 public:
  struct Callbacks {
    std::function<void(const v1::StylizeResponse&)> on_response;
    std::function<void(const absl::Status&)> on_done;
  };

  // Queues a request (frames or a control). False once the stream is half-closed or broken
  // (a write failed: the final status says why).
  bool Write(v1::StylizeRequest request);
  // Half-closes after the queued requests. Idempotent.
  void WritesDone();
  // Cancels the call: on_done gets CANCELLED. Does nothing once the stream is over.
  void Cancel();

 private:
  friend class Client;
  AsyncStylizeStream(std::unique_ptr<grpc::ClientContext> context, Callbacks callbacks,
                     std::shared_ptr<AsyncStreamSet> set);
  // Starts the call with `config` as its first message; `self` keeps the stream alive until OnDone.
  void Start(v1::StyleService::Stub* stub, const v1::StylizeConfig& config, std::shared_ptr<AsyncStylizeStream> self);

  void OnWriteDone(bool ok) override;
  void OnReadDone(bool ok) override;
  void OnDone(const grpc::Status& status) override;
  // With the lock held: starts the next write, or the half-close when the queue is empty.
  void SendNextLocked();

  // Shared with Cancel, which may run on any thread; released in OnDone.
  std::shared_ptr<grpc::ClientContext> context_;
  Callbacks callbacks_;
  std::shared_ptr<AsyncStreamSet> set_;
  std::shared_ptr<AsyncStylizeStream> self_;
  v1::StylizeResponse response_;
  std::mutex mutex_;
  std::deque<v1::StylizeRequest> queue_;
  v1::StylizeRequest in_flight_;
  bool writing_ = false, closing_ = false, closed_ = false, broken_ = false;
};

// The async streams of one Client that have not yet ended. Why the Client waits for them:
// a stream's ClientContext holds the channel, and a channel whose last reference goes on
// one of gRPC's callback threads tears down the thread pool that thread belongs to (with
// Debian's gRPC 1.51: a double free of its completion queue, as ASan reported in CI).
class AsyncStreamSet {
 public:
  void Add(const std::shared_ptr<AsyncStylizeStream>& stream);
  // Called by a stream once it is done with gRPC's objects and its on_done has returned.
  void Remove(AsyncStylizeStream* stream);
  // Cancels the streams still in the set and waits until it is empty.
  void CancelAllAndWait();

 private:
  std::mutex mutex_;
  std::condition_variable emptied_;
  std::map<const AsyncStylizeStream*, std::weak_ptr<AsyncStylizeStream>> live_;
};

}  // namespace motionstyle
