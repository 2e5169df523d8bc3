// File: process_setup.h
//
// Process-wide settings every motionprior program that runs libtorch wants,
// applied once at the top of main():
// - How idle OpenMP workers wait (OMP_WAIT_POLICY). Servers keep them passive:
//   spinning workers take the cores the gRPC threads and other requests need,
//   and on a loaded 2-core machine that made small tensor ops 100x slower.
//   Training, evaluation and benchmarks own the machine while they run and
//   want them active: every parallel op then starts without waking sleeping
//   threads (training step 829 -> 742 ms, 2-thread Encode 6.5 -> 2.9 ms;
//   issue 13). libgomp reads the variable when it loads, before main, so when
//   it is unset the program re-executes itself with it set (once; an explicit
//   value in the environment is respected).
// - Denormal floats are flushed to zero (FTZ/DAZ). The decoder's Gaussian
//   masks exp(-u^2) and their gradients underflow into denormals in ~4 % of
//   entries, and matrix products over such data run ~6x slower (training step
//   849 -> 508 ms). Values below 1.2e-38 change nothing the model computes.
//   Set before any worker thread starts, so every thread inherits it.
// - Memory (MemoryUse). Offline programs: glibc malloc keeps freed memory
//   instead of returning it to the OS, and serves large tensors from the heap
//   rather than fresh mmaps: page faults on freshly mapped 100 MB tensors cost
//   as much as the arithmetic (TOOLCHAIN.md: roughly halves a training step).
//   A long-running server must give memory back after a burst of large
//   requests instead (with the offline settings its RSS stayed at 2.2 GB for
//   good; issue 18): large blocks are fresh mmaps unmapped when freed, the
//   heap is trimmed, and the number of malloc arenas (each keeps its own free
//   memory, and gRPC runs many threads) is bounded.
// - libtorch's intra-op thread count.
#ifndef MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_
#define MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_

namespace motionprior {

enum class WorkerWait {
  kPassive,  // Servers and anything sharing the cores with other work.
  kActive,   // Offline programs that own the cores (training, evaluation, benchmarks).
};

enum class MemoryUse {
  kKeep,    // Offline programs: freed memory stays for the next step.
  kReturn,  // Servers: freed memory goes back to the OS.
};

// `threads` <= 0 keeps libtorch's default. May not return (re-exec).
void ConfigureProcess(int argc, char** argv, int threads, WorkerWait wait = WorkerWait::kPassive,
                      MemoryUse memory = MemoryUse::kKeep);

}  // namespace motionprior

#endif  // MOTIONPRIOR_CORE_UTIL_PROCESS_SETUP_H_
