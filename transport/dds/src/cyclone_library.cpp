// Every dds_* function ncs calls, defined here as a forward to libddsc opened with dlopen on
// first use. Linked directly, libddsc and what only it pulls in (iceoryx, libssl, libacl)
// cost every ncs process 1 to 3 ms of loading and relocation at start-up, a third of
// `ncs --version`, though most processes never open a DDS link.
//
// Each definition below repeats the declaration in <dds/dds.h>, so the compiler checks that
// the signatures agree; a function ncs starts to use without adding it here is a link error.
#include "ncs/dds/cyclone_library.hpp"

#include <dds/dds.h>

#include <atomic>

#include "ncs/transport/shared_library.hpp"

#ifndef NCS_CYCLONE_DDS_SONAME
#error "NCS_CYCLONE_DDS_SONAME (libddsc's soname) is set by transport/dds/CMakeLists.txt"
#endif

namespace ncs::dds {

namespace {

#define NCS_CYCLONE_FUNCTIONS(X)              \
  X(dds_create_domain)                        \
  X(dds_create_listener)                      \
  X(dds_create_participant)                   \
  X(dds_create_qos)                           \
  X(dds_create_reader)                        \
  X(dds_create_topic)                         \
  X(dds_create_waitset)                       \
  X(dds_create_writer)                        \
  X(dds_delete)                               \
  X(dds_delete_listener)                      \
  X(dds_delete_qos)                           \
  X(dds_get_offered_deadline_missed_status)   \
  X(dds_get_participant)                      \
  X(dds_get_publication_matched_status)       \
  X(dds_get_requested_deadline_missed_status) \
  X(dds_get_sample_lost_status)               \
  X(dds_get_sample_rejected_status)           \
  X(dds_get_status_mask)                      \
  X(dds_get_subscription_matched_status)      \
  X(dds_lset_data_available)                  \
  X(dds_lset_requested_deadline_missed)       \
  X(dds_qset_data_representation)             \
  X(dds_qset_deadline)                        \
  X(dds_qset_durability)                      \
  X(dds_qset_history)                         \
  X(dds_qset_ignorelocal)                     \
  X(dds_qset_partition1)                      \
  X(dds_qset_prop)                            \
  X(dds_qset_reliability)                     \
  X(dds_return_loan)                          \
  X(dds_set_status_mask)                      \
  X(dds_strretcode)                           \
  X(dds_take)                                 \
  X(dds_waitset_attach)                       \
  X(dds_waitset_detach)                       \
  X(dds_waitset_wait)                         \
  X(dds_write)

struct CycloneFunctions {
#define NCS_CYCLONE_POINTER(name) decltype(&::name) name = nullptr;
  NCS_CYCLONE_FUNCTIONS(NCS_CYCLONE_POINTER)
#undef NCS_CYCLONE_POINTER
};

std::atomic<bool> loaded{false};

constexpr const char* kWhat = "Cyclone DDS";

CycloneFunctions open_cyclone() {
  transport::SharedLibrary library(NCS_CYCLONE_DDS_SONAME, kWhat);
  CycloneFunctions f;
#define NCS_CYCLONE_RESOLVE(name) \
  f.name = reinterpret_cast<decltype(f.name)>(library.symbol(#name));
  NCS_CYCLONE_FUNCTIONS(NCS_CYCLONE_RESOLVE)
#undef NCS_CYCLONE_RESOLVE
  library.keep_loaded();  // the forwards point into it from now on
  loaded.store(true, std::memory_order_release);
  return f;
}

// A throwing initialiser leaves the static uninitialised: the next call tries again.
const CycloneFunctions& cyclone() {
  static const CycloneFunctions functions = open_cyclone();
  return functions;
}

}  // namespace

void load_cyclone_dds() { static_cast<void>(cyclone()); }

bool cyclone_dds_is_loaded() noexcept { return loaded.load(std::memory_order_acquire); }

std::string cyclone_dds_library_file() {
  return transport::shared_library_file(
      reinterpret_cast<const void*>(cyclone().dds_create_participant), kWhat);
}

}  // namespace ncs::dds

using ncs::dds::cyclone;

extern "C" {

dds_entity_t dds_create_domain(const dds_domainid_t domain, const char* config) {
  return cyclone().dds_create_domain(domain, config);
}
dds_listener_t* dds_create_listener(void* arg) { return cyclone().dds_create_listener(arg); }
dds_entity_t dds_create_participant(const dds_domainid_t domain, const dds_qos_t* qos,
                                    const dds_listener_t* listener) {
  return cyclone().dds_create_participant(domain, qos, listener);
}
dds_qos_t* dds_create_qos(void) { return cyclone().dds_create_qos(); }
dds_entity_t dds_create_reader(dds_entity_t participant_or_subscriber, dds_entity_t topic,
                               const dds_qos_t* qos, const dds_listener_t* listener) {
  return cyclone().dds_create_reader(participant_or_subscriber, topic, qos, listener);
}
dds_entity_t dds_create_topic(dds_entity_t participant, const dds_topic_descriptor_t* descriptor,
                              const char* name, const dds_qos_t* qos,
                              const dds_listener_t* listener) {
  return cyclone().dds_create_topic(participant, descriptor, name, qos, listener);
}
dds_entity_t dds_create_waitset(dds_entity_t participant) {
  return cyclone().dds_create_waitset(participant);
}
dds_entity_t dds_create_writer(dds_entity_t participant_or_publisher, dds_entity_t topic,
                               const dds_qos_t* qos, const dds_listener_t* listener) {
  return cyclone().dds_create_writer(participant_or_publisher, topic, qos, listener);
}
dds_return_t dds_delete(dds_entity_t entity) { return cyclone().dds_delete(entity); }
void dds_delete_listener(dds_listener_t* __restrict listener) {
  cyclone().dds_delete_listener(listener);
}
void dds_delete_qos(dds_qos_t* __restrict qos) { cyclone().dds_delete_qos(qos); }
dds_return_t dds_get_offered_deadline_missed_status(dds_entity_t writer,
                                                    dds_offered_deadline_missed_status_t* status) {
  return cyclone().dds_get_offered_deadline_missed_status(writer, status);
}
dds_entity_t dds_get_participant(dds_entity_t entity) {
  return cyclone().dds_get_participant(entity);
}
dds_return_t dds_get_publication_matched_status(dds_entity_t writer,
                                                dds_publication_matched_status_t* status) {
  return cyclone().dds_get_publication_matched_status(writer, status);
}
dds_return_t dds_get_requested_deadline_missed_status(
    dds_entity_t reader, dds_requested_deadline_missed_status_t* status) {
  return cyclone().dds_get_requested_deadline_missed_status(reader, status);
}
dds_return_t dds_get_sample_lost_status(dds_entity_t reader, dds_sample_lost_status_t* status) {
  return cyclone().dds_get_sample_lost_status(reader, status);
}
dds_return_t dds_get_sample_rejected_status(dds_entity_t reader,
                                            dds_sample_rejected_status_t* status) {
  return cyclone().dds_get_sample_rejected_status(reader, status);
}
dds_return_t dds_get_status_mask(dds_entity_t entity, uint32_t* mask) {
  return cyclone().dds_get_status_mask(entity, mask);
}
dds_return_t dds_get_subscription_matched_status(dds_entity_t reader,
                                                 dds_subscription_matched_status_t* status) {
  return cyclone().dds_get_subscription_matched_status(reader, status);
}
void dds_lset_data_available(dds_listener_t* __restrict listener,
                             dds_on_data_available_fn callback) {
  cyclone().dds_lset_data_available(listener, callback);
}
void dds_lset_requested_deadline_missed(dds_listener_t* __restrict listener,
                                        dds_on_requested_deadline_missed_fn callback) {
  cyclone().dds_lset_requested_deadline_missed(listener, callback);
}
void dds_qset_data_representation(dds_qos_t* __restrict qos, uint32_t n,
                                  const dds_data_representation_id_t* values) {
  cyclone().dds_qset_data_representation(qos, n, values);
}
void dds_qset_deadline(dds_qos_t* __restrict qos, dds_duration_t deadline) {
  cyclone().dds_qset_deadline(qos, deadline);
}
void dds_qset_durability(dds_qos_t* __restrict qos, dds_durability_kind_t kind) {
  cyclone().dds_qset_durability(qos, kind);
}
void dds_qset_history(dds_qos_t* __restrict qos, dds_history_kind_t kind, int32_t depth) {
  cyclone().dds_qset_history(qos, kind, depth);
}
void dds_qset_ignorelocal(dds_qos_t* __restrict qos, dds_ignorelocal_kind_t ignore) {
  cyclone().dds_qset_ignorelocal(qos, ignore);
}
void dds_qset_partition1(dds_qos_t* __restrict qos, const char* __restrict name) {
  cyclone().dds_qset_partition1(qos, name);
}
void dds_qset_prop(dds_qos_t* __restrict qos, const char* name, const char* value) {
  cyclone().dds_qset_prop(qos, name, value);
}
void dds_qset_reliability(dds_qos_t* __restrict qos, dds_reliability_kind_t kind,
                          dds_duration_t max_blocking_time) {
  cyclone().dds_qset_reliability(qos, kind, max_blocking_time);
}
dds_return_t dds_return_loan(dds_entity_t entity, void** buf, int32_t bufsz) {
  return cyclone().dds_return_loan(entity, buf, bufsz);
}
dds_return_t dds_set_status_mask(dds_entity_t entity, uint32_t mask) {
  return cyclone().dds_set_status_mask(entity, mask);
}
const char* dds_strretcode(dds_return_t ret) { return cyclone().dds_strretcode(ret); }
dds_return_t dds_take(dds_entity_t reader_or_condition, void** buf, dds_sample_info_t* si,
                      size_t bufsz, uint32_t maxs) {
  return cyclone().dds_take(reader_or_condition, buf, si, bufsz, maxs);
}
dds_return_t dds_waitset_attach(dds_entity_t waitset, dds_entity_t entity, dds_attach_t x) {
  return cyclone().dds_waitset_attach(waitset, entity, x);
}
dds_return_t dds_waitset_detach(dds_entity_t waitset, dds_entity_t entity) {
  return cyclone().dds_waitset_detach(waitset, entity);
}
dds_return_t dds_waitset_wait(dds_entity_t waitset, dds_attach_t* xs, size_t nxs,
                              dds_duration_t reltimeout) {
  return cyclone().dds_waitset_wait(waitset, xs, nxs, reltimeout);
}
dds_return_t dds_write(dds_entity_t writer, const void* data) {
  return cyclone().dds_write(writer, data);
}

}  // extern "C"
