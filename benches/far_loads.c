// What a far partner costs on this machine, outside granalign: a loop of dependent arithmetic
// (about what the force pass does between two pairs) with, every 8th iteration, loads of one
// random place in a 2 GiB array, the way the force pass reaches a partner stored far back; the
// loads feed a branch, as a pair's overlap test does. Three shapes of that far access:
//   1 line                    one cache line (one column of the partner),
//   7 lines in one page       seven lines of one 4 KiB page (the partner's seven values in one record),
//   7 lines in 7 pages        seven lines in seven random pages (seven columns, granalign's layout),
// each without and with a software prefetch 16 far accesses (128 iterations) ahead, on 4 KiB
// pages and on 2 MiB pages (madvise(MADV_HUGEPAGE)). One thread; pin it (taskset -c 1).
//   gcc -O2 benches/far_loads.c -o /tmp/far_loads && taskset -c 1 /tmp/far_loads
// docs/decisions/0012-far-partners.md.
#define _GNU_SOURCE
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
#include <sys/mman.h>
#include <xmmintrin.h>

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void anon_huge(void) {
  FILE *f = fopen("/proc/meminfo", "r");
  char line[256];
  while (f && fgets(line, sizeof line, f))
    if (strncmp(line, "AnonHugePages", 13) == 0) printf("  (%s", line), printf(")\n");
  if (f) fclose(f);
}

int main(void) {
  const size_t n = (size_t)1 << 28;  /* 2 GiB of doubles */
  const size_t m = (size_t)1 << 21;  /* iterations, a far access every 8th */
  uint64_t *idx = malloc(m * sizeof(uint64_t));
  uint64_t s = 88172645463325252ull;
  for (size_t k = 0; k < m; k++) { s ^= s << 13; s ^= s >> 7; s ^= s << 17; idx[k] = s % (n - 4096); }
  const char *shape[] = {"1 line", "7 lines in one page", "7 lines in 7 pages"};
  for (int huge = 0; huge < 2; huge++) {
    double *a = mmap(0, n * 8, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (a == MAP_FAILED) { perror("mmap"); return 1; }
    if (huge) madvise(a, n * 8, MADV_HUGEPAGE);
    for (size_t i = 0; i < n; i += 512) a[i] = (double)i;
    printf("%s pages:", huge ? "2 MiB" : "4 KiB");
    anon_huge();
    /* arithmetic alone, for the baseline */
    double t0 = now(), acc = 0;
    for (size_t k = 0; k < m; k++) { double x = (double)k; for (int q = 0; q < 12; q++) x = x * 1.0000001 + 0.5; acc += x; }
    double base = (now() - t0) * 1e9 / m;
    printf("  arithmetic alone: %.1f ns per iteration (%g)\n", base, acc);
    for (int mode = 0; mode < 3; mode++)
      for (int d = 0; d <= 16; d += 16) {
        /* the k-th far access's c-th line: its page from idx[k] (mode 1) or from idx[k + c] (mode 2) */
#define LINE(k, c) (mode == 0 ? idx[k] : mode == 1 ? (idx[k] & ~511ull) + 64 * (c) : idx[((k) + 97 * (c)) % m])
        t0 = now();
        acc = 0;
        for (size_t k = 0; k < m; k++) {
          double x = (double)k;
          for (int q = 0; q < 12; q++) x = x * 1.0000001 + 0.5;
          acc += x;
          if ((k & 7) == 0) {
            int lines = mode == 0 ? 1 : 7;
            if (d && k + 8 * d < m)
              for (int c = 0; c < lines; c++) _mm_prefetch((const char *)&a[LINE(k + 8 * d, c)], _MM_HINT_T0);
            double y = 0;
            for (int c = 0; c < lines; c++) y += a[LINE(k, c)];
            if (y > acc) acc += 1e-30 * y;
          }
        }
        double t = (now() - t0) * 1e9 / m;
        printf("  %-20s prefetch %s: %6.1f ns per iteration, %6.0f ns per far access beyond the arithmetic (%g)\n", shape[mode], d ? "16 ahead" : "none    ", t, 8 * (t - base), acc);
      }
    munmap(a, n * 8);
  }
  return 0;
}
