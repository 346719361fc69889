/* The C publisher: the force/torque driver of benchmarks/node_bench.py's runs with publisher='c'.
 *
 * A driver that streams at 7 kHz is written in C or C++; this one, on rcl with no Python, sends
 * what the Python publisher sends in the same pacing: argv[1] holds serialized WrenchStamped rows
 * (uint32 count, then per row uint32 length and the bytes), sent in turn, each with the send time
 * (CLOCK_REALTIME) written into its header stamp (bytes 4-12); argv[2] messages a second, argv[3]
 * messages in all, on 'wrench' (reliable, depth 1000).  Pacing catches up: it publishes whatever
 * is due, then sleeps 0.2 ms.
 *
 * The protocol on its standard streams: once a subscriber has matched it prints "ready"; then each
 * line "warm" sends one warm-up input (the first row, stamped 2^31-1 s: the harness leaves its results
 * out) and a line "go" starts the timed inputs.  The warm-ups come from this writer, not the harness's:
 * a result of one proves that the node's reader has matched this writer too (its own match with the
 * reader, the "ready", does not, and what it sends before that is lost).  When all are sent it writes
 * the send times (int64 ns each) to argv[4] and prints
 * "done CPU_SECONDS ACHIEVED_RATE" (its own CPU while sending); it ends when its input closes.
 * node_bench.build_c_program() compiles it against the ROS headers and libraries it finds. */
#include "rcl_setup.h"
#include <rmw/serialized_message.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__geometry_msgs__msg__WrenchStamped(void);

static double seconds(clockid_t clock) {
  struct timespec t; clock_gettime(clock, &t);
  return t.tv_sec + t.tv_nsec / 1e9;
}

static double cpu_seconds(void) {
  struct rusage use; getrusage(RUSAGE_SELF, &use);
  return use.ru_utime.tv_sec + use.ru_utime.tv_usec / 1e6 + use.ru_stime.tv_sec + use.ru_stime.tv_usec / 1e6;
}

int main(int argc, char **argv) {
  if (argc < 5) { fprintf(stderr, "usage: c_publisher ROWS RATE TOTAL STAMPS_OUT\n"); return 2; }
  const double rate = atof(argv[2]);
  const long total = atol(argv[3]);
  FILE *f = fopen(argv[1], "rb");
  if (!f) { perror(argv[1]); return 2; }
  uint32_t count = 0;
  if (fread(&count, 4, 1, f) != 1 || count == 0) { fprintf(stderr, "%s: no rows\n", argv[1]); return 2; }
  rmw_serialized_message_t *rows = calloc(count, sizeof *rows);
  rcl_allocator_t alloc = rcl_get_default_allocator();
  for (uint32_t k = 0; k < count; ++k) {
    uint32_t len = 0;
    if (fread(&len, 4, 1, f) != 1 || len < 12) { fprintf(stderr, "%s: row %u is cut short\n", argv[1], k); return 2; }
    rows[k] = rmw_get_zero_initialized_serialized_message();
    CHECK(rmw_serialized_message_init(&rows[k], len, &alloc));
    if (fread(rows[k].buffer, 1, len, f) != len) { fprintf(stderr, "%s: row %u is cut short\n", argv[1], k); return 2; }
    rows[k].buffer_length = len;
  }
  fclose(f);
  int64_t *stamps = malloc(sizeof *stamps * (size_t)(total > 0 ? total : 1));
  rcl_context_t ctx = rcl_get_zero_initialized_context();
  rcl_node_t node = rcl_get_zero_initialized_node();
  if (start_node("node_bench_driver", &ctx, &node) != 0) return 1;
  rcl_publisher_t pub = rcl_get_zero_initialized_publisher();
  rcl_publisher_options_t po = rcl_publisher_get_default_options();
  po.qos = reliable_1000();
  CHECK(rcl_publisher_init(&pub, &node,
      rosidl_typesupport_c__get_message_type_support_handle__geometry_msgs__msg__WrenchStamped(), "wrench", &po));
  size_t matched = 0;
  for (double until = seconds(CLOCK_MONOTONIC) + 30; matched == 0 && seconds(CLOCK_MONOTONIC) < until;) {
    CHECK(rcl_publisher_get_subscription_count(&pub, &matched));
    if (!matched) { struct timespec t = {0, 50000000}; nanosleep(&t, NULL); }
  }
  if (!matched) { fprintf(stderr, "no subscriber on 'wrench' within 30 s\n"); return 1; }
  printf("ready\n"); fflush(stdout);
  char line[64];
  for (;;) {
    if (!fgets(line, sizeof line, stdin)) { fprintf(stderr, "no go\n"); return 1; }
    if (strncmp(line, "go", 2) == 0) break;
    if (strncmp(line, "warm", 4) != 0) { fprintf(stderr, "unknown command %s", line); return 1; }
    const int32_t warm_sec = INT32_MAX; const uint32_t warm_nanosec = 0;
    memcpy(rows[0].buffer + 4, &warm_sec, 4); memcpy(rows[0].buffer + 8, &warm_nanosec, 4);
    if (rcl_publish_serialized_message(&pub, &rows[0], NULL) != RCL_RET_OK) rcl_reset_error();
  }
  const double cpu0 = cpu_seconds();
  const double start = seconds(CLOCK_MONOTONIC);
  long sent = 0;
  while (sent < total) {
    long due = (long)((seconds(CLOCK_MONOTONIC) - start) * rate) + 1;
    if (due > total) due = total;
    for (; sent < due; ++sent) {
      rmw_serialized_message_t *row = &rows[sent % count];
      struct timespec now; clock_gettime(CLOCK_REALTIME, &now);
      int32_t sec = (int32_t)now.tv_sec; uint32_t nanosec = (uint32_t)now.tv_nsec;
      memcpy(row->buffer + 4, &sec, 4); memcpy(row->buffer + 8, &nanosec, 4);
      if (rcl_publish_serialized_message(&pub, row, NULL) != RCL_RET_OK) rcl_reset_error();
      stamps[sent] = (int64_t)now.tv_sec * 1000000000LL + now.tv_nsec;
    }
    struct timespec nap = {0, 200000};
    nanosleep(&nap, NULL);
  }
  const double achieved = sent / (seconds(CLOCK_MONOTONIC) - start);
  const double cpu = cpu_seconds() - cpu0;
  FILE *out = fopen(argv[4], "wb");
  if (!out || fwrite(stamps, sizeof *stamps, (size_t)sent, out) != (size_t)sent) { perror(argv[4]); return 1; }
  fclose(out);
  printf("done %.6f %.3f\n", cpu, achieved); fflush(stdout);
  while (fgets(line, sizeof line, stdin)) {}   /* keep the writer until the harness is done */
  rcl_publisher_fini(&pub, &node);
  for (uint32_t k = 0; k < count; ++k) rmw_serialized_message_fini(&rows[k]);
  free(rows); free(stamps);
  rcl_node_fini(&node); rcl_shutdown(&ctx); rcl_context_fini(&ctx);
  return 0;
}
