/* sge_decode: decode raw sge samples with the generated header.
 *
 *   sge_decode SERVICE < RECORDS
 *
 * RECORDS is a stream of samples of one fixed-size topic, each the user
 * header's bytes followed by the payload's bytes, exactly as they lie in
 * iceoryx2's shared memory (what `read_mocap.py --dump FILE` and
 * `read_belief.py --dump FILE` in examples/python write). SERVICE is one of
 * sge/mocap/frame, sge/belief/state, sge/learner/event, sge/core/heartbeat.
 * One line per sample on stdout; a sample with bad values (a count over the
 * capacity, an unknown enum value, invalid text) is printed with "BAD" and
 * counted; the exit status is 1 if any was bad or the input was cut short.
 *
 * Build: cc -std=c11 -Wall -Wextra -Werror -I examples/c examples/c/sge_decode.c
 */
#include <stdio.h>
#include <string.h>

#include "sge_types.h"

static unsigned long bad = 0;

/* Copies the text of a NUL-padded char[n] into out (n + 1 bytes); returns 0
 * if it is not printable ASCII/UTF-8 continuation bytes without control
 * characters (a full UTF-8 check is beyond this example). */
static int fixed_str(const uint8_t *bytes, size_t n, char *out) {
  size_t len = 0;
  while (len < n && bytes[len] != 0) len++;
  for (size_t i = 0; i < len; i++) {
    if (bytes[i] < 0x20 || bytes[i] == 0x7f) return 0;
  }
  memcpy(out, bytes, len);
  out[len] = 0;
  return 1;
}

static int read_exact(void *buf, size_t n) {
  size_t got = fread(buf, 1, n, stdin);
  if (got == n) return 1;
  if (got != 0) {
    fprintf(stderr, "sge_decode: input cut short (%zu of %zu bytes)\n", got, n);
    bad++;
  }
  return 0;
}

static void mocap(const sge_SampleHeader *h, const sge_MocapFrame *f) {
  uint32_t n = f->body_count;
  int ok = n <= sge_MAX_BODIES;
  if (!ok) n = sge_MAX_BODIES;
  printf("seq %llu frame %u bodies %u", (unsigned long long)h->sequence, f->frame_number,
         f->body_count);
  for (uint32_t i = 0; i < n; i++) {
    const sge_RigidBody *b = &f->bodies[i];
    char name[sizeof b->name.bytes + 1];
    if (!fixed_str(b->name.bytes, sizeof b->name.bytes, name)) {
      ok = 0;
      continue;
    }
    printf(" %s%s(%.1f,%.1f,%.1f)", name, b->valid == 1 ? "" : "!", b->translation_mm[0],
           b->translation_mm[1], b->translation_mm[2]);
  }
  if (!ok) {
    printf(" BAD");
    bad++;
  }
  printf("\n");
}

static void belief(const sge_SampleHeader *h, const sge_BeliefState *s) {
  uint32_t n = s->belief_count;
  int ok = n <= sge_MAX_BELIEFS;
  if (!ok) n = sge_MAX_BELIEFS;
  printf("seq %llu state %016llx beliefs %u", (unsigned long long)h->sequence,
         (unsigned long long)s->state_id, s->belief_count);
  for (uint32_t i = 0; i < n; i++) {
    const sge_BeliefSnapshot *b = &s->beliefs[i];
    uint32_t m = b->percept_count;
    if (m > sge_MAX_PERCEPTS) {
      ok = 0;
      m = sge_MAX_PERCEPTS;
    }
    printf(" [%u%s", b->belief_id, b->stale ? " stale" : "");
    for (uint32_t j = 0; j < m; j++) {
      char name[sizeof b->percepts[j].name.bytes + 1];
      char value[sizeof b->percepts[j].value.bytes + 1];
      if (!fixed_str(b->percepts[j].name.bytes, sizeof name - 1, name) ||
          !fixed_str(b->percepts[j].value.bytes, sizeof value - 1, value)) {
        ok = 0;
        continue;
      }
      printf(" %s=%s", name, value);
    }
    printf("]");
  }
  if (!ok) {
    printf(" BAD");
    bad++;
  }
  printf("\n");
}

static void event(const sge_SampleHeader *h, const sge_LearnerEvent *e) {
  const char *kind = sge_LearnerEventKind_name(e->kind);
  const char *behavior = sge_LearnerBehavior_name(e->behavior);
  char label[sizeof e->label.bytes + 1];
  int ok = kind && behavior && fixed_str(e->label.bytes, sizeof e->label.bytes, label);
  printf("seq %llu %s behavior %s task %u tasks %u novelty %.3f mastery %.3f label '%s'%s\n",
         (unsigned long long)h->sequence, kind ? kind : "?", behavior ? behavior : "?",
         e->task_id, e->task_count, e->novelty, e->mastery, ok ? label : "", ok ? "" : " BAD");
  if (!ok) bad++;
}

static void heartbeat(const sge_SampleHeader *h, const sge_Heartbeat *b) {
  printf("seq %llu beat %llu at %llu\n", (unsigned long long)h->sequence,
         (unsigned long long)b->sequence, (unsigned long long)b->at_ns);
}

int main(int argc, char **argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: sge_decode SERVICE < RECORDS\n");
    return 2;
  }
  const char *service = argv[1];
  sge_SampleHeader h;
  unsigned long n = 0;
  /* Static: the payloads are large for a stack (BeliefState is 8 KiB). */
  static union {
    sge_MocapFrame mocap;
    sge_BeliefState belief;
    sge_LearnerEvent event;
    sge_Heartbeat heartbeat;
  } p;
  size_t size;
  if (strcmp(service, sge_SERVICE_MOCAP_FRAME) == 0) {
    size = sizeof p.mocap;
  } else if (strcmp(service, sge_SERVICE_BELIEF_STATE) == 0) {
    size = sizeof p.belief;
  } else if (strcmp(service, sge_SERVICE_LEARNER_EVENT) == 0) {
    size = sizeof p.event;
  } else if (strcmp(service, sge_SERVICE_CORE_HEARTBEAT) == 0) {
    size = sizeof p.heartbeat;
  } else {
    fprintf(stderr, "sge_decode: %s is not a topic this example decodes\n", service);
    return 2;
  }
  while (read_exact(&h, sizeof h) && read_exact(&p, size)) {
    n++;
    if (size == sizeof p.mocap && strcmp(service, sge_SERVICE_MOCAP_FRAME) == 0) {
      mocap(&h, &p.mocap);
    } else if (strcmp(service, sge_SERVICE_BELIEF_STATE) == 0) {
      belief(&h, &p.belief);
    } else if (strcmp(service, sge_SERVICE_LEARNER_EVENT) == 0) {
      event(&h, &p.event);
    } else {
      heartbeat(&h, &p.heartbeat);
    }
  }
  fprintf(stderr, "sge_decode: %lu samples, %lu bad\n", n, bad);
  return bad ? 1 : 0;
}
