#include "core/model/device.h"

#include <ATen/ATen.h>
#include <torch/cuda.h>

#include "absl/strings/str_cat.h"

namespace motionprior::model {

absl::StatusOr<c10::Device> ParseDevice(const std::string& name) {
  const int64_t gpus = at::hasCUDA() ? static_cast<int64_t>(torch::cuda::device_count()) : 0;
  if (name == "auto") return gpus > 0 ? c10::Device(c10::kCUDA, 0) : c10::Device(c10::kCPU);
  c10::Device device(c10::kCPU);
  try {
    device = c10::Device(name);
  } catch (const c10::Error&) {
    return absl::InvalidArgumentError(absl::StrCat("device '", name, "': expected cpu, cuda, cuda:N or auto"));
  }
  if (device.is_cpu()) return device;
  if (!device.is_cuda()) {
    return absl::InvalidArgumentError(absl::StrCat("device '", name, "': only cpu and cuda devices are supported"));
  }
  if (!at::hasCUDA()) {
    return absl::FailedPreconditionError(absl::StrCat(
        "device '", name, "': this build's libtorch has no CUDA support (build against a CUDA libtorch: "
        "tools/gpu/train_on_gpu.sh)"));
  }
  if (gpus == 0 || (device.has_index() && device.index() >= gpus)) {
    return absl::FailedPreconditionError(absl::StrCat("device '", name, "': this machine has ", gpus, " CUDA device",
                                                      gpus == 1 ? "" : "s"));
  }
  if (!device.has_index()) device = c10::Device(c10::kCUDA, 0);
  return device;
}

MotionBatch MotionBatchOn(const MotionBatch& batch, const c10::Device& device) {
  auto on = [&](const at::Tensor& t) { return t.defined() ? t.to(device) : t; };
  MotionBatch moved;
  moved.rotations = on(batch.rotations);
  moved.translation = on(batch.translation);
  moved.tau = on(batch.tau);
  moved.padding = on(batch.padding);
  moved.betas = on(batch.betas);
  moved.duration = on(batch.duration);
  moved.start_time = on(batch.start_time);
  moved.origin = on(batch.origin);
  moved.heading = on(batch.heading);
  return moved;
}

}  // namespace motionprior::model
