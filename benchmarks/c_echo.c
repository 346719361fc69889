/* The C echo: the floor under the Python echo of benchmarks/node_bench.py (target 'c_echo').
 *
 * The same loop as the node's wrench thread, in C on rcl, with no Python and no classification:
 * wait on 'wrench' (WrenchStamped, best effort, depth 1000), take every queued message serialized,
 * and for each publish a pre-serialized ContactSituations on 'contact_situations' (reliable, depth
 * 1000) with the input's header stamp copied in.  The result's bytes come from the file argv[1]
 * (written by node_bench with the Python encoder).  With a second file argv[2], it also publishes that
 * pre-serialized ContactEstimate on 'contact_estimate' (reliable, depth 1000) after each result, the
 * stamp copied in the same way: the I/O of the node with its tracker, the floor under it.  SIGINT or
 * SIGTERM ends it with exit code 0.
 * node_bench.build_c_program() compiles it against the ROS headers and libraries it finds. */
#include "rcl_setup.h"
#include <rmw/serialized_message.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__geometry_msgs__msg__WrenchStamped(void);
extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactSituations(void);
extern const rosidl_message_type_support_t *
rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactEstimate(void);

static volatile sig_atomic_t stop = 0;
static void on_sig(int s) { (void)s; stop = 1; }

/* Read the pre-serialized message in ``path`` into ``out`` (allocated): 0, or 2 after an error. */
static int read_template(const char *path, rmw_serialized_message_t *out, rcutils_allocator_t *alloc) {
  FILE *f = fopen(path, "rb");
  if (!f) { perror(path); return 2; }
  unsigned char tmpl[4096]; size_t tlen = fread(tmpl, 1, sizeof tmpl, f); fclose(f);
  if (tlen < 12) { fprintf(stderr, "%s: template too short\n", path); return 2; }
  *out = rmw_get_zero_initialized_serialized_message();
  if (rmw_serialized_message_init(out, tlen, alloc) != RMW_RET_OK) return 2;
  memcpy(out->buffer, tmpl, tlen); out->buffer_length = tlen;
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2) { fprintf(stderr, "usage: echo RESULT_TEMPLATE [ESTIMATE_TEMPLATE]\n"); return 2; }
  const int estimates = argc > 2;
  signal(SIGINT, on_sig); signal(SIGTERM, on_sig);
  rcl_allocator_t alloc = rcl_get_default_allocator();
  rmw_serialized_message_t out, out_estimate;
  if (read_template(argv[1], &out, &alloc) != 0) return 2;
  if (estimates && read_template(argv[2], &out_estimate, &alloc) != 0) return 2;
  rcl_context_t ctx = rcl_get_zero_initialized_context();
  rcl_node_t node = rcl_get_zero_initialized_node();
  if (start_node("contact_state_estimator", &ctx, &node) != 0) return 1;
  rcl_subscription_t sub = rcl_get_zero_initialized_subscription();
  rcl_subscription_options_t so = rcl_subscription_get_default_options();
  so.qos = rmw_qos_profile_sensor_data; so.qos.depth = 1000;
  CHECK(rcl_subscription_init(&sub, &node,
      rosidl_typesupport_c__get_message_type_support_handle__geometry_msgs__msg__WrenchStamped(), "wrench", &so));
  rcl_publisher_t pub = rcl_get_zero_initialized_publisher();
  rcl_publisher_options_t po = rcl_publisher_get_default_options();
  po.qos = reliable_1000();
  CHECK(rcl_publisher_init(&pub, &node,
      rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactSituations(),
      "contact_situations", &po));
  rcl_publisher_t pub_estimate = rcl_get_zero_initialized_publisher();
  if (estimates) {
    CHECK(rcl_publisher_init(&pub_estimate, &node,
        rosidl_typesupport_c__get_message_type_support_handle__contact_state_msgs__msg__ContactEstimate(),
        "contact_estimate", &po));
  }
  rcl_wait_set_t ws = rcl_get_zero_initialized_wait_set();
  CHECK(rcl_wait_set_init(&ws, 1, 0, 0, 0, 0, 0, &ctx, alloc));
  rmw_serialized_message_t in = rmw_get_zero_initialized_serialized_message();
  CHECK(rmw_serialized_message_init(&in, 1024, &alloc));
  while (!stop && rcl_context_is_valid(&ctx)) {
    CHECK(rcl_wait_set_clear(&ws));
    CHECK(rcl_wait_set_add_subscription(&ws, &sub, NULL));
    rcl_ret_t w = rcl_wait(&ws, RCL_MS_TO_NS(100));
    if (w == RCL_RET_TIMEOUT) continue;
    if (w != RCL_RET_OK) break;
    while (take_serialized(&sub, &in)) {
      memcpy(out.buffer + 4, in.buffer + 4, 8);   /* header.stamp: sec, nanosec */
      if (rcl_publish_serialized_message(&pub, &out, NULL) != RCL_RET_OK) rcl_reset_error();
      if (estimates) {
        memcpy(out_estimate.buffer + 4, in.buffer + 4, 8);
        if (rcl_publish_serialized_message(&pub_estimate, &out_estimate, NULL) != RCL_RET_OK) rcl_reset_error();
      }
    }
  }
  if (estimates) rcl_publisher_fini(&pub_estimate, &node);
  rcl_publisher_fini(&pub, &node); rcl_subscription_fini(&sub, &node); rcl_wait_set_fini(&ws);
  rcl_node_fini(&node); rcl_shutdown(&ctx); rcl_context_fini(&ctx);
  return 0;
}
