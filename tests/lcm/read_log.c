/* Reads an ncs event log with LCM's C reader and the C types lcm-gen makes from msgs/:
 * prints "CHANNEL events decoded" per loop channel, and exits 1 if any sensor or truth
 * event fails to decode or sample indices go backwards in the plant's truth stream.
 * Truth is on the authenticated control plane: its body is followed by a 44-byte trailer
 * (sender, sequence number, "NCA1", tag; transport/lcm control_auth.hpp), which a reader
 * that does not verify skips. */
#include <lcm/eventlog.h>
#include <stdio.h>
#include <string.h>

#include "ncs_sensor_t.h"
#include "ncs_truth_t.h"

enum { kTrailerBytes = 44, kTagBytes = 16 };

/* The length of the body before a control-plane trailer; -1 without one. */
static int body_length(const lcm_eventlog_event_t* ev) {
  const int n = (int)ev->datalen;
  if (n < kTrailerBytes) return -1;
  return memcmp((const char*)ev->data + n - kTagBytes - 4, "NCA1", 4) == 0 ? n - kTrailerBytes : -1;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: read_log EVENTS.lcmlog\n");
    return 2;
  }
  lcm_eventlog_t* log = lcm_eventlog_create(argv[1], "r");
  if (!log) {
    fprintf(stderr, "read_log: cannot open %s\n", argv[1]);
    return 2;
  }
  long sensor = 0, sensor_ok = 0, truth = 0, truth_ok = 0;
  int64_t last_k = -1;
  int ordered = 1;
  lcm_eventlog_event_t* ev;
  while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
    if (strcmp(ev->channel, "NCS_SENSOR") == 0) {
      ncs_sensor_t m;
      ++sensor;
      if (ncs_sensor_t_decode(ev->data, 0, (int)ev->datalen, &m) == (int)ev->datalen) {
        ++sensor_ok;
        ncs_sensor_t_decode_cleanup(&m);
      }
    } else if (strcmp(ev->channel, "NCS_TRUTH") == 0) {
      ncs_truth_t m;
      ++truth;
      const int body = body_length(ev);
      if (body >= 0 && ncs_truth_t_decode(ev->data, 0, body, &m) == body) {
        ++truth_ok;
        if (m.k <= last_k) ordered = 0;
        last_k = m.k;
        ncs_truth_t_decode_cleanup(&m);
      }
    }
    lcm_eventlog_free_event(ev);
  }
  lcm_eventlog_destroy(log);
  printf("NCS_SENSOR %ld %ld\nNCS_TRUTH %ld %ld\n", sensor, sensor_ok, truth, truth_ok);
  return (sensor_ok == sensor && truth_ok == truth && ordered && truth > 0) ? 0 : 1;
}
