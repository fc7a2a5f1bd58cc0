// Remembers which remote endpoints a writer or reader has matched, by GUID, so that the
// service can wait until its reply writer has matched the requester's reply reader (the
// lost-reply race) and a client can wait until it has matched the instance it addresses.
// Fast DDS 2.9 does not implement get_matched_subscriptions(), hence the listener.
#pragma once

#include <fastdds/rtps/common/Guid.h>
#include <fastdds/rtps/common/InstanceHandle.h>

#include <chrono>
#include <condition_variable>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <functional>
#include <mutex>
#include <set>
#include <vector>

namespace rdesign::dds {

class MatchTracker {
 public:
  void Update(const eprosima::fastrtps::rtps::InstanceHandle_t& handle, int change) {
    const eprosima::fastrtps::rtps::GUID_t guid = eprosima::fastrtps::rtps::iHandle2GUID(handle);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (change > 0) {
        matched_.insert(guid);
      } else if (change < 0) {
        matched_.erase(guid);
      }
    }
    changed_.notify_all();
  }

  bool HasPrefix(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return HasPrefixLocked(prefix);
  }

  // True once an endpoint of the participant `prefix` is matched, false on timeout.
  bool WaitForPrefix(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix,
                     std::chrono::steady_clock::duration timeout) const {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return HasPrefixLocked(prefix); });
  }

  std::size_t count() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return matched_.size();
  }
  // The matched endpoints' GUIDs.
  std::vector<eprosima::fastrtps::rtps::GUID_t> guids() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return {matched_.begin(), matched_.end()};
  }

 private:
  bool HasPrefixLocked(const eprosima::fastrtps::rtps::GuidPrefix_t& prefix) const {
    for (const auto& guid : matched_) {
      if (guid.guidPrefix == prefix) return true;
    }
    return false;
  }

  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::set<eprosima::fastrtps::rtps::GUID_t> matched_;
};

// Writer listener that feeds a MatchTracker.
class WriterMatchListener : public eprosima::fastdds::dds::DataWriterListener {
 public:
  void on_publication_matched(
      eprosima::fastdds::dds::DataWriter*,
      const eprosima::fastdds::dds::PublicationMatchedStatus& info) override {
    tracker.Update(info.last_subscription_handle, info.current_count_change);
  }
  MatchTracker tracker;
};

// Reader listener that feeds a MatchTracker; `on_data` (optional) is called on new data.
class ReaderMatchListener : public eprosima::fastdds::dds::DataReaderListener {
 public:
  void on_subscription_matched(
      eprosima::fastdds::dds::DataReader*,
      const eprosima::fastdds::dds::SubscriptionMatchedStatus& info) override {
    tracker.Update(info.last_publication_handle, info.current_count_change);
  }
  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    if (on_data) on_data(reader);
  }
  MatchTracker tracker;
  // Called on the listener thread when samples arrive, with the reader that holds them (valid
  // already while create_datareader is returning); set before the reader is created. Fast DDS
  // 2.9 calls it holding that reader's lock: it must not wait for a lock whose holder may call
  // into the reader (take, lookup_instance, delete), or the two threads deadlock.
  std::function<void(eprosima::fastdds::dds::DataReader*)> on_data;
};

}  // namespace rdesign::dds
