// File: process_setup.h
//
// Process-wide settings every motionprior program that runs libtorch wants,
// applied once at the top of main():
// - OpenMP workers wait passively (OMP_WAIT_POLICY=passive). Spinning workers
//   take the cores other threads need; on a loaded 2-core machine that made
//   small tensor ops 100x slower. libgomp reads the variable when it loads,
//   before main, so when it is unset the program re-executes itself with it
//   set (once; an explicit value is respected).
// - glibc malloc keeps freed memory instead of returning it to the OS, and
//   serves large tensors from the heap rather than fresh mmaps: page faults on
//   freshly mapped 100 MB tensors cost as much as the arithmetic
//   (TOOLCHAIN.md: roughly halves a training step).
// - libtorch's intra-op thread count.
#ifndef MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_
#define MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_

namespace motionprior {

// `threads` <= 0 keeps libtorch's default. May not return (re-exec).
void ConfigureProcess(int argc, char** argv, int threads);

}  // namespace motionprior

#endif  // MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_
