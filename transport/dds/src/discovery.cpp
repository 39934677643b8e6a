#include "ncs/dds/discovery.hpp"

#include <fmt/format.h>
#include <time.h>

#include "ncs/dds/entity.hpp"

namespace ncs::dds {

namespace {

std::int64_t now_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// One waitset on the entity's own status condition; the mask gains `status` for the wait
// and gets its old value back afterwards (listeners set on the entity keep working).
template <class CurrentCount>
bool wait_for(dds_entity_t entity, std::uint32_t status, std::uint32_t count,
              std::int64_t timeout_ns, std::string_view what, CurrentCount current) {
  if (current() >= count) return true;
  const std::int64_t deadline = now_ns() + timeout_ns;
  std::uint32_t old_mask = 0;
  check(dds_get_status_mask(entity, &old_mask), fmt::format("dds_get_status_mask({})", what));
  check(dds_set_status_mask(entity, old_mask | status),
        fmt::format("dds_set_status_mask({})", what));
  const dds_entity_t participant =
      check(dds_get_participant(entity), fmt::format("dds_get_participant({})", what));
  Entity waitset(dds_create_waitset(participant), fmt::format("dds_create_waitset({})", what));
  check(dds_waitset_attach(waitset.get(), entity, 0), fmt::format("dds_waitset_attach({})", what));
  bool reached = false;
  for (;;) {
    if (current() >= count) {
      reached = true;
      break;
    }
    const std::int64_t left = deadline - now_ns();
    if (left <= 0) break;
    check(dds_waitset_wait(waitset.get(), nullptr, 0, left),
          fmt::format("dds_waitset_wait({})", what));
  }
  check(dds_waitset_detach(waitset.get(), entity), fmt::format("dds_waitset_detach({})", what));
  check(dds_set_status_mask(entity, old_mask), fmt::format("dds_set_status_mask({})", what));
  return reached;
}

}  // namespace

std::uint32_t matched_readers(dds_entity_t writer, std::string_view what) {
  dds_publication_matched_status_t st{};
  check(dds_get_publication_matched_status(writer, &st),
        fmt::format("dds_get_publication_matched_status({})", what));
  return st.current_count;
}

std::uint32_t matched_writers(dds_entity_t reader, std::string_view what) {
  dds_subscription_matched_status_t st{};
  check(dds_get_subscription_matched_status(reader, &st),
        fmt::format("dds_get_subscription_matched_status({})", what));
  return st.current_count;
}

bool wait_for_matched_readers(dds_entity_t writer, std::uint32_t count, std::int64_t timeout_ns,
                              std::string_view what) {
  return wait_for(writer, DDS_PUBLICATION_MATCHED_STATUS, count, timeout_ns, what,
                  [&] { return matched_readers(writer, what); });
}

bool wait_for_matched_writers(dds_entity_t reader, std::uint32_t count, std::int64_t timeout_ns,
                              std::string_view what) {
  return wait_for(reader, DDS_SUBSCRIPTION_MATCHED_STATUS, count, timeout_ns, what,
                  [&] { return matched_writers(reader, what); });
}

}  // namespace ncs::dds
