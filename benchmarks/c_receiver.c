/* The C receiver: the consumer of benchmarks/node_bench.py's runs with receiver='c'.
 *
 * A controller that takes a 7 kHz result stream is written in C or C++; this is such a consumer,
 * on rcl, with no Python.  It subscribes to 'contact_situations' (ContactSituations, reliable,
 * depth 1000, as the node publishes it) and, with argv[3] == "1", to 'contact_estimate'
 * (ContactEstimate, the same QoS; only counted).  It waits on both, takes every queued message
 * serialized, and keeps each result's bytes with its arrival time (CLOCK_REALTIME, the clock of
 * the inputs' header stamps).  It stops once argv[2] seconds pass without a result after the
 * benchmark has written argv[1].sent (its timed inputs are out), or after 120 s without that file
 * or any result, or on SIGINT/SIGTERM, and then writes (the names of the Python receiver's files):
 *   argv[1].raw        the results: per result, int64 arrival (ns), uint32 length, the bytes;
 *   argv[1].estimates  the number of estimates taken;
 *   argv[1].cpu        its own CPU seconds (user + system) until it stopped receiving.
 * It writes argv[1].ready once it has a result (and an estimate, when it counts them): the
 * benchmark's warm-ups go on until then.
 * node_bench.build_c_program() compiles it against the ROS headers and libraries it finds. */
#include "rcl_setup.h"
#include <rmw/serialized_message.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactSituations(void);
extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactEstimate(void);

static volatile sig_atomic_t stop = 0;
static void on_sig(int s) { (void)s; stop = 1; }

static int64_t now_ns(clockid_t clock) {
  struct timespec t; clock_gettime(clock, &t);
  return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

static unsigned char *kept = NULL;   /* the results as written to argv[1] */
static size_t kept_len = 0, kept_cap = 0;

static int keep(int64_t arrival, const unsigned char *data, uint32_t len) {
  size_t need = kept_len + 12 + len;
  if (need > kept_cap) {
    size_t cap = kept_cap ? kept_cap : (size_t)1 << 24;
    while (cap < need) cap *= 2;
    unsigned char *grown = realloc(kept, cap);
    if (!grown) return -1;
    kept = grown; kept_cap = cap;
  }
  memcpy(kept + kept_len, &arrival, 8); memcpy(kept + kept_len + 8, &len, 4);
  memcpy(kept + kept_len + 12, data, len);
  kept_len = need;
  return 0;
}

static int write_text(const char *path, const char *suffix, const char *text) {
  char name[4096]; snprintf(name, sizeof name, "%s%s", path, suffix);
  FILE *f = fopen(name, "w");
  if (!f) { perror(name); return -1; }
  fputs(text, f); fclose(f);
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 4) { fprintf(stderr, "usage: c_receiver OUT IDLE_SECONDS ESTIMATES(0|1)\n"); return 2; }
  const int64_t idle = (int64_t)(atof(argv[2]) * 1e9);
  const int estimates = strcmp(argv[3], "1") == 0;
  signal(SIGINT, on_sig); signal(SIGTERM, on_sig);
  rcl_allocator_t alloc = rcl_get_default_allocator();
  rcl_context_t ctx = rcl_get_zero_initialized_context();
  rcl_node_t node = rcl_get_zero_initialized_node();
  if (start_node("node_bench_receiver", &ctx, &node) != 0) return 1;
  rcl_subscription_options_t so = rcl_subscription_get_default_options();
  so.qos = reliable_1000();
  rcl_subscription_t results = rcl_get_zero_initialized_subscription();
  CHECK(rcl_subscription_init(&results, &node,
      rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactSituations(),
      "contact_situations", &so));
  rcl_subscription_t estimate = rcl_get_zero_initialized_subscription();
  if (estimates) {
    CHECK(rcl_subscription_init(&estimate, &node,
        rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactEstimate(),
        "contact_estimate", &so));
  }
  rcl_wait_set_t ws = rcl_get_zero_initialized_wait_set();
  CHECK(rcl_wait_set_init(&ws, 2, 0, 0, 0, 0, 0, &ctx, alloc));
  rmw_serialized_message_t in = rmw_get_zero_initialized_serialized_message();
  CHECK(rmw_serialized_message_init(&in, 4096, &alloc));
  long long estimated = 0, taken = 0;
  int ready = 0;
  const int64_t start = now_ns(CLOCK_MONOTONIC);
  int64_t last = start;
  char sent_name[4096]; snprintf(sent_name, sizeof sent_name, "%s.sent", argv[1]);
  int sent = 0;
  while (!stop && rcl_context_is_valid(&ctx)) {
    const int64_t mono = now_ns(CLOCK_MONOTONIC);
    if (!sent) sent = access(sent_name, F_OK) == 0;
    if (sent && taken && mono - last >= idle) break;
    if ((!sent || !taken) && mono - start >= 120000000000LL) break;
    CHECK(rcl_wait_set_clear(&ws));
    CHECK(rcl_wait_set_add_subscription(&ws, &results, NULL));
    if (estimates) CHECK(rcl_wait_set_add_subscription(&ws, &estimate, NULL));
    rcl_ret_t w = rcl_wait(&ws, RCL_MS_TO_NS(50));
    if (w == RCL_RET_TIMEOUT) continue;
    if (w != RCL_RET_OK) break;
    const int64_t arrival = now_ns(CLOCK_REALTIME);
    int got = 0;
    while (take_serialized(&results, &in)) {
      if (keep(arrival, in.buffer, (uint32_t)in.buffer_length) != 0) { fprintf(stderr, "out of memory\n"); return 1; }
      ++taken; got = 1;
    }
    while (estimates && take_serialized(&estimate, &in)) ++estimated;
    if (got) last = now_ns(CLOCK_MONOTONIC);
    if (!ready && taken > 0 && (!estimates || estimated > 0)) {
      if (write_text(argv[1], ".ready", "1") != 0) return 1;
      ready = 1;
    }
  }
  struct rusage use; getrusage(RUSAGE_SELF, &use);
  const double cpu = use.ru_utime.tv_sec + use.ru_utime.tv_usec / 1e6 + use.ru_stime.tv_sec + use.ru_stime.tv_usec / 1e6;
  char name[4096]; snprintf(name, sizeof name, "%s.raw", argv[1]);
  FILE *f = fopen(name, "wb");
  if (!f || fwrite(kept, 1, kept_len, f) != kept_len) { perror(name); return 1; }
  fclose(f);
  char text[64];
  snprintf(text, sizeof text, "%lld", estimated);
  if (write_text(argv[1], ".estimates", text) != 0) return 1;
  snprintf(text, sizeof text, "%.6f", cpu);
  if (write_text(argv[1], ".cpu", text) != 0) return 1;
  rmw_serialized_message_fini(&in);
  if (estimates) rcl_subscription_fini(&estimate, &node);
  rcl_subscription_fini(&results, &node); rcl_wait_set_fini(&ws);
  rcl_node_fini(&node); rcl_shutdown(&ctx); rcl_context_fini(&ctx);
  return 0;
}
