#include "core/util/process_setup.h"

#include <ATen/Parallel.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace motionprior {

void ConfigureProcess(int /*argc*/, char** argv, int threads) {
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", /*overwrite=*/0);
    execv("/proc/self/exe", argv);
    // exec failed (e.g. no /proc): carry on with spinning workers.
    std::fprintf(stderr, "note: could not re-execute with OMP_WAIT_POLICY=passive; set it in the environment\n");
  }
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_MMAP_MAX, 0);
  if (threads > 0) at::set_num_threads(threads);
}

}  // namespace motionprior
