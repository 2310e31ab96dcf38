/* The machine's own stalls, seen from outside the Python interpreter.

   A SCHED_FIFO 70 thread (above every thread of the stack, whose loops run at 50), memory locked,
   that only sleeps to absolute 1 ms boundaries of CLOCK_MONOTONIC and counts how late it wakes.
   No interpreter, no lock, no allocation: a late wake-up is the kernel or the host not running
   the virtual CPU in time. It ruled out Python as the cause of the stalls in docs/performance.md
   ("The machine, seen from outside the interpreter").

       gcc -O2 -o /tmp/stall_observer tools/stall_observer.c
       /tmp/stall_observer 40              # 40 s: histogram of the lateness to stderr
       /tmp/stall_observer 40 list         # also each wake-up later than 5 ms: "<s since start> <ms>"

   Without the right to SCHED_FIFO it says so and runs at normal priority (then its figures
   include the scheduler's delays, not only the machine's). */
#define _GNU_SOURCE
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <time.h>

#define PERIOD_NS 1000000LL
#define BINS 12 /* 0, 1, ..., 10 ms and >= 11 ms */

static long long now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1000000000LL + t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 2 || atof(argv[1]) <= 0) {
        fprintf(stderr, "usage: %s SECONDS [list]\n", argv[0]);
        return 2;
    }
    double seconds = atof(argv[1]);
    int list = argc > 2;
    struct sched_param param = {.sched_priority = 70};
    if (sched_setscheduler(0, SCHED_FIFO, &param) != 0) perror("stall_observer: SCHED_FIFO 70 not applied");
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) perror("stall_observer: mlockall");
    long long start = now_ns(), next = start + PERIOD_NS, end = start + (long long)(seconds * 1e9);
    long long worst = 0, wakes = 0, over5 = 0, over10 = 0;
    long long hist[BINS] = {0};
    while (next < end) {
        struct timespec at = {next / 1000000000LL, next % 1000000000LL};
        clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL);
        long long woke = now_ns(), late = woke - next;
        int bin = (int)(late / 1000000LL);
        hist[bin < BINS - 1 ? bin : BINS - 1]++;
        wakes++;
        if (late > worst) worst = late;
        if (late > 5000000LL) {
            over5++;
            if (list) printf("%.3f %.2f\n", (next - start) * 1e-9, late * 1e-6);
        }
        if (late > 10000000LL) over10++;
        /* the next boundary after the wake-up: a stall is one late wake-up, not a burst */
        next += PERIOD_NS;
        while (next < woke) next += PERIOD_NS;
    }
    for (int i = 0; i < BINS; i++)
        fprintf(stderr, "%s%2d ms late: %lld\n", i == BINS - 1 ? ">=" : "  ", i, hist[i]);
    fprintf(stderr, "stall_observer: %lld wake-ups, worst %.2f ms late, %lld later than 5 ms, %lld later than 10 ms\n",
            wakes, worst * 1e-6, over5, over10);
    return 0;
}
