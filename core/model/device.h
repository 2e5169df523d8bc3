// File: device.h
//
// Where the network's tensors live. Training runs on the CPU by default and on
// a CUDA device when the trainer is built against a CUDA-enabled libtorch and
// asked for one (docs/training.md, "Training on a GPU"); everything else in
// the project (serving, completion, evaluation tools) stays on the CPU.
// Batches are made on the CPU (MakeMotionBatch) and moved as a whole.
#ifndef MOTIONPRIOR_CORE_MODEL_DEVICE_H_
#define MOTIONPRIOR_CORE_MODEL_DEVICE_H_

#include <ATen/core/Tensor.h>
#include <c10/core/Device.h>

#include <string>

#include "absl/status/statusor.h"
#include "core/model/motion_batch.h"

namespace motionprior::model {

// "cpu", "cuda", "cuda:N", or "auto" (the first CUDA device when this build
// and machine have one, else the CPU). Refuses a CUDA device this libtorch
// cannot use, naming what is missing.
absl::StatusOr<c10::Device> ParseDevice(const std::string& name);

// Every tensor of `batch` on `device` (a copy; the CPU batch is unchanged).
MotionBatch MotionBatchOn(const MotionBatch& batch, const c10::Device& device);

}  // namespace motionprior::model

#endif  // MOTIONPRIOR_CORE_MODEL_DEVICE_H_
