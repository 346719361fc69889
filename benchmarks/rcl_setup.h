/* What the node benchmark's C programs (c_echo.c, c_publisher.c, c_receiver.c) share: the error
 * check, starting a context and a node on rcl, the drain loop's take, and the result topics' QoS.  node_bench.build_c_program() rebuilds a program
 * when this header changes. */
#ifndef NODE_BENCH_RCL_SETUP_H
#define NODE_BENCH_RCL_SETUP_H

#include <rcl/rcl.h>
#include <rcl/error_handling.h>
#include <rmw/qos_profiles.h>
#include <stdio.h>

/* Return 1 from the calling function, with rcl's error, when an rcl call fails. */
#define CHECK(x) do { rcl_ret_t r_ = (x); if (r_ != RCL_RET_OK) { fprintf(stderr, "%s: %d %s\n", #x, (int)r_, rcl_get_error_string().str); return 1; } } while (0)

/* A context and a node called ``name`` (both zero-initialized by the caller); 0, or 1 after an error. */
static inline int start_node(const char *name, rcl_context_t *ctx, rcl_node_t *node) {
  rcl_init_options_t io = rcl_get_zero_initialized_init_options();
  CHECK(rcl_init_options_init(&io, rcl_get_default_allocator()));
  CHECK(rcl_init(0, NULL, &io, ctx));
  CHECK(rcl_init_options_fini(&io));
  rcl_node_options_t no = rcl_node_get_default_options();
  CHECK(rcl_node_init(node, name, "", ctx, &no));
  return 0;
}

/* Take the next queued message of ``sub`` serialized into ``in``: 1, or 0 when none is left (or the take
 * failed, its error cleared): the drain loop of each wake-up. */
static inline int take_serialized(const rcl_subscription_t *sub, rmw_serialized_message_t *in) {
  rcl_ret_t t = rcl_take_serialized_message(sub, in, NULL, NULL);
  if (t == RCL_RET_OK) return 1;
  if (t != RCL_RET_SUBSCRIPTION_TAKE_FAILED) rcl_reset_error();
  return 0;
}

/* The QoS of the node's result topics, and of the benchmark's wrench publisher: reliable, depth 1000. */
static inline rmw_qos_profile_t reliable_1000(void) {
  rmw_qos_profile_t qos = rmw_qos_profile_default;
  qos.depth = 1000; qos.reliability = RMW_QOS_POLICY_RELIABILITY_RELIABLE;
  return qos;
}

#endif
