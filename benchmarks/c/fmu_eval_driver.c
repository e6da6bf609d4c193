/* Microseconds per derivative evaluation of an FMI 3.0 Model Exchange FMU: the C loop of
 * benchmarks/bench_fmu_eval.py. Usage: fmu_eval_driver <FMU binary (.so)> <N> <number of states>
 * <instantiation token>; prints "<best us per evaluation of 7 runs of N> <checksum>". One evaluation is
 * fmi3SetContinuousStates + fmi3GetContinuousStateDerivatives. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi3FunctionTypes.h"
#define LOAD(T, name) T* name = (T*)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 2; }
int main(int argc, char** argv) {
  void* lib;
  long n, i;
  size_t nx, j;
  struct timespec t0, t1;
  double *x, *dx, acc = 0, best = 1e300, us;
  int rep;
  fmi3Instance inst;
  if (argc != 5) { fprintf(stderr, "usage: %s FMU-BINARY N NX TOKEN\n", argv[0]); return 2; }
  lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  n = atol(argv[2]);
  nx = (size_t)atol(argv[3]);
  if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 2; }
  LOAD(fmi3InstantiateModelExchangeTYPE, fmi3InstantiateModelExchange)
  LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode)
  LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode)
  LOAD(fmi3EnterContinuousTimeModeTYPE, fmi3EnterContinuousTimeMode)
  LOAD(fmi3GetContinuousStatesTYPE, fmi3GetContinuousStates)
  LOAD(fmi3SetContinuousStatesTYPE, fmi3SetContinuousStates)
  LOAD(fmi3GetContinuousStateDerivativesTYPE, fmi3GetContinuousStateDerivatives)
  LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance)
  inst = fmi3InstantiateModelExchange("bench", argv[4], "", fmi3False, fmi3False, NULL, NULL);
  if (!inst) return 3;
  fmi3EnterInitializationMode(inst, fmi3False, 0.0, 0.0, fmi3False, 0.0);
  fmi3ExitInitializationMode(inst);
  fmi3EnterContinuousTimeMode(inst);
  x = calloc(nx, sizeof(double)); dx = calloc(nx, sizeof(double));
  fmi3GetContinuousStates(inst, x, nx);
  for (rep = 0; rep < 7; ++rep) {  /* best of 7: the least disturbed run */
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (i = 0; i < n; ++i) {
      x[0] += 1e-12;
      if (fmi3SetContinuousStates(inst, x, nx) != fmi3OK) return 4;
      if (fmi3GetContinuousStateDerivatives(inst, dx, nx) != fmi3OK) return 4;
      for (j = 0; j < nx; ++j) acc += dx[j];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    us = ((t1.tv_sec - t0.tv_sec) * 1e9 + (t1.tv_nsec - t0.tv_nsec)) / 1e3 / n;
    if (us < best) best = us;
  }
  printf("%.6f %g\n", best, acc);
  fmi3FreeInstance(inst);
  return 0;
}
