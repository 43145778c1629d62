#include "replay_handle.hpp"

#include "frame_convert.hpp"

#include <cstring>
#include <exception>
#include <new>
#include <utility>

namespace imucap::capi {

ReplayHandle::ReplayHandle(std::unique_ptr<runtime::Replay> replay)
    : replay_(std::move(replay)), worker_([this] { work(); }) {}

ReplayHandle::~ReplayHandle() {
  cancel_.store(true, std::memory_order_release);
  {
    const std::lock_guard lock(mutex_);
    changed_.notify_all();
  }
  if (worker_.joinable()) worker_.join();
}

void ReplayHandle::work() {
  Outcome end;
  try {
    const auto deliver = [this](const runtime::Snapshot& snapshot) {
      imucap_frame frame;
      std::memset(&frame, 0, sizeof(frame));
      frame.struct_size = sizeof(frame);
      toFrame(snapshot, frame);
      frame.age_us = 0;
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [this] {
        return queue_.size() < kQueuedFrames || cancel_.load(std::memory_order_acquire);
      });
      if (cancel_.load(std::memory_order_acquire)) return false;
      queue_.push_back(frame);
      changed_.notify_all();
      return true;
    };
    auto summary = replay_->run(deliver, clock_, &cancel_);
    if (!summary) {
      end = fromError(summary.error());
    } else if (!summary->damaged.empty()) {
      end = failure(IMUCAP_ERROR_CORRUPT, summary->damaged);
    }
  } catch (const std::bad_alloc&) {
    end = failure(IMUCAP_ERROR_NO_MEMORY, "out of memory");
  } catch (const std::exception& e) {
    end = failure(IMUCAP_ERROR_INTERNAL, std::string("unexpected exception: ") + e.what());
  } catch (...) {
    end = failure(IMUCAP_ERROR_INTERNAL, "unexpected exception");
  }
  const std::lock_guard lock(mutex_);
  end_ = std::move(end);
  finished_ = true;
  changed_.notify_all();
}

std::int32_t ReplayHandle::next(imucap_frame& out) {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [this] { return !queue_.empty() || finished_; });
  if (!queue_.empty()) {
    const std::uint32_t size = out.struct_size;
    out = queue_.front();
    out.struct_size = size;
    queue_.pop_front();
    changed_.notify_all();
    error_.clear();
    return 1;
  }
  error_ = end_.message;
  return end_.code;
}

}  // namespace imucap::capi
