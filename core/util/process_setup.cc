#include "core/util/process_setup.h"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace motionprior {

void ConfigureProcess(int /*argc*/, char** argv, int threads, WorkerWait wait) {
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    const char* policy = wait == WorkerWait::kActive ? "active" : "passive";
    setenv("OMP_WAIT_POLICY", policy, /*overwrite=*/0);
    execv("/proc/self/exe", argv);
    // exec failed (e.g. no /proc): carry on with libgomp's default.
    std::fprintf(stderr, "note: could not re-execute with OMP_WAIT_POLICY=%s; set it in the environment\n", policy);
  }
  at::globalContext().setFlushDenormal(true);
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_MAX, 0);
  if (threads > 0) at::set_num_threads(threads);
}

}  // namespace motionprior
