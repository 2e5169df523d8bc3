#include "core/util/process_setup.h"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace motionprior {

void ConfigureProcess(int /*argc*/, char** argv, int threads, WorkerWait wait, MemoryUse memory) {
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    const char* policy = wait == WorkerWait::kActive ? "active" : "passive";
    setenv("OMP_WAIT_POLICY", policy, /*overwrite=*/0);
    execv("/proc/self/exe", argv);
    // exec failed (e.g. no /proc): carry on with libgomp's default.
    std::fprintf(stderr, "note: could not re-execute with OMP_WAIT_POLICY=%s; set it in the environment\n", policy);
  }
  at::globalContext().setFlushDenormal(true);
  if (memory == MemoryUse::kKeep) {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_MMAP_MAX, 0);
  } else {
    // A fixed threshold (glibc's default one grows to 32 MB after large frees,
    // and the heap then keeps what it serves); trimming above 16 MB free.
    mallopt(M_MMAP_THRESHOLD, 1 << 20);
    mallopt(M_TRIM_THRESHOLD, 16 << 20);
    mallopt(M_ARENA_MAX, 4);
  }
  if (threads > 0) at::set_num_threads(threads);
}

}  // namespace motionprior
