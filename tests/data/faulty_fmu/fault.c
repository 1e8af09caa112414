/* A misbehaving doStep for the reliability tests: pilaw.c's law, compiled with its
 * fmi2DoStep renamed to pilaw_doStep, behind this one. The environment variable
 * PAMSIM_TEST_FAULT chooses what happens at the 20th step: "segv" (a segmentation
 * fault), "abort", "exit" (exit(0) inside the step) or "hang" (the step never
 * returns); "print" prints a line on stdout at every step; unset, the law runs as it
 * is.
 */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

fmi2Status pilaw_doStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior);

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior) {
  static long steps = 0;
  const char *fault = getenv("PAMSIM_TEST_FAULT");
  if (fault && !strcmp(fault, "print")) {
    printf("a line from the FMU\n");
    fflush(stdout);
  }
  if (fault && ++steps == 20) {
    if (!strcmp(fault, "segv")) raise(SIGSEGV);
    if (!strcmp(fault, "abort")) abort();
    if (!strcmp(fault, "exit")) exit(0);
    if (!strcmp(fault, "hang")) for (;;) pause();
  }
  return pilaw_doStep(c, t, h, no_prior);
}
