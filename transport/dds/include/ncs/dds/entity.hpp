// RAII owners of Cyclone DDS entities and QoS objects, and the return-code check every
// dds_* call goes through, so a failure names the call and the topic it was for.
#pragma once

#include <dds/dds.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

namespace ncs::dds {

/// A Cyclone DDS call failed; what() names the call, its subject and dds_strretcode().
class DdsError : public std::runtime_error {
 public:
  DdsError(std::string_view what, dds_return_t code);
  [[nodiscard]] dds_return_t code() const { return code_; }

 private:
  dds_return_t code_;
};

/// Returns `ret` unless it is negative (a DDS_RETCODE_* or a failed entity creation); then
/// throws DdsError with `what`, e.g. "dds_create_writer(topic ncs_sensor)".
dds_return_t check(dds_return_t ret, std::string_view what);

/// Owns one dds_entity_t (participant, domain, topic, reader, writer, waitset, condition):
/// move-only, dds_delete() on destruction (which also deletes its children).
class Entity {
 public:
  Entity() noexcept = default;
  /// Takes `handle` after check(handle, what): a failed creation throws here.
  Entity(dds_entity_t handle, std::string_view what);
  Entity(Entity&& other) noexcept;
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity() { reset(); }

  [[nodiscard]] dds_entity_t get() const noexcept { return handle_; }
  [[nodiscard]] bool valid() const noexcept { return handle_ > 0; }
  /// Deletes the entity now (a delete that fails is reported on stderr: destructors cannot
  /// throw, and a failed delete only leaks).
  void reset() noexcept;

 private:
  dds_entity_t handle_ = 0;
  std::string what_;  // for the delete-failure message
};

struct QosDeleter {
  void operator()(dds_qos_t* q) const noexcept { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;
/// dds_create_qos(), never null (throws std::bad_alloc).
QosPtr make_qos();

struct ListenerDeleter {
  void operator()(dds_listener_t* l) const noexcept { dds_delete_listener(l); }
};
using ListenerPtr = std::unique_ptr<dds_listener_t, ListenerDeleter>;
/// dds_create_listener(arg), never null.
ListenerPtr make_listener(void* arg);

}  // namespace ncs::dds
