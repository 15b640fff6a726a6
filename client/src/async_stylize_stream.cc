#include "motionstyle/async_stylize_stream.h"

#include <vector>

#include "motionstyle/client.h"

namespace motionstyle {

AsyncStylizeStream::AsyncStylizeStream(std::unique_ptr<grpc::ClientContext> context, Callbacks callbacks,
                                       std::shared_ptr<AsyncStreamSet> set)
    : context_(std::move(context)), callbacks_(std::move(callbacks)), set_(std::move(set)) {}

void AsyncStylizeStream::Start(v1::StyleService::Stub* stub, const v1::StylizeConfig& config,
                               std::shared_ptr<AsyncStylizeStream> self) {
  self_ = std::move(self);
  stub->async()->Stylize(context_.get(), this);
  v1::StylizeRequest first;
  *first.mutable_config() = config;
  Write(std::move(first));
  StartRead(&response_);
  // The writing side holds the call open until WritesDone (or a failed write): writes come
  // from outside gRPC's callbacks, and must not race OnDone.
  AddHold();
  StartCall();
}

bool AsyncStylizeStream::Write(v1::StylizeRequest request) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closing_ || broken_) return false;
  queue_.push_back(std::move(request));
  if (!writing_) SendNextLocked();
  return true;
}

void AsyncStylizeStream::WritesDone() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closing_) return;
  closing_ = true;
  if (!writing_) SendNextLocked();
}

void AsyncStylizeStream::Cancel() {
  // Not under a lock: the cancel may run this stream's reactions on this thread.
  std::shared_ptr<grpc::ClientContext> context = std::atomic_load(&context_);
  if (context != nullptr) context->TryCancel();
}

void AsyncStylizeStream::SendNextLocked() {
  if (!queue_.empty() && !broken_) {
    writing_ = true;
    in_flight_ = std::move(queue_.front());
    queue_.pop_front();
    StartWrite(&in_flight_);
    return;
  }
  writing_ = false;
  if ((closing_ || broken_) && !closed_) {
    closed_ = true;
    if (!broken_) StartWritesDone();
    RemoveHold();
  }
}

void AsyncStylizeStream::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!ok) {
    // The call is over on the server's side; the status (OnDone) says why.
    broken_ = true;
    queue_.clear();
  }
  SendNextLocked();
}

void AsyncStylizeStream::OnReadDone(bool ok) {
  if (!ok) {
    // The server's side ended (OnDone follows once the writing side lets go).
    std::lock_guard<std::mutex> lock(mutex_);
    broken_ = true;
    queue_.clear();
    if (!writing_) SendNextLocked();
    return;
  }
  if (callbacks_.on_response) callbacks_.on_response(response_);
  StartRead(&response_);
}

void AsyncStylizeStream::OnDone(const grpc::Status& status) {
  {
    // A stream the server ended while the caller still writes: stop taking requests.
    std::lock_guard<std::mutex> lock(mutex_);
    broken_ = true;
    queue_.clear();
  }
  // The call is over: let go of it (and of the channel its context holds) while the Client
  // is sure to be alive, waiting in its destructor if it is going (AsyncStreamSet).
  std::atomic_store(&context_, std::shared_ptr<grpc::ClientContext>());
  if (callbacks_.on_done) callbacks_.on_done(FromGrpcStatus(status));
  set_->Remove(this);  // the Client may go from here on
  self_.reset();       // may destroy this
}

void AsyncStreamSet::Add(const std::shared_ptr<AsyncStylizeStream>& stream) {
  std::lock_guard<std::mutex> lock(mutex_);
  live_[stream.get()] = stream;
}

void AsyncStreamSet::Remove(AsyncStylizeStream* stream) {
  std::lock_guard<std::mutex> lock(mutex_);
  live_.erase(stream);
  if (live_.empty()) emptied_.notify_all();
}

void AsyncStreamSet::CancelAllAndWait() {
  std::vector<std::shared_ptr<AsyncStylizeStream>> running;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [key, stream] : live_)
      if (auto locked = stream.lock()) running.push_back(std::move(locked));
  }
  // Outside the lock: a cancel may end a stream, and so call Remove, on this thread.
  for (const auto& stream : running) stream->Cancel();
  running.clear();
  std::unique_lock<std::mutex> lock(mutex_);
  emptied_.wait(lock, [&] { return live_.empty(); });
}

}  // namespace motionstyle
