// Wire requests as the service converts them (server/convert.h,
// server/completion_input.h), before any model runs: the first byte picks
// the message (Encode, Decode, Sample, Complete); the rest is its protobuf
// encoding. The shapes are those of the shipped prior (m = 8, D = 256, S = 8).
#include <cstddef>
#include <cstdint>

#include <google/protobuf/stubs/logging.h>

#include "motionprior/v1/motion_prior.pb.h"
#include "server/completion_input.h"
#include "server/convert.h"

namespace ms = motionprior::server;

// Protobuf logs every string field with invalid UTF-8 it parses (an error it
// then reports by failing the parse): silenced, or the log grows by tens of
// megabytes in ten minutes and the fuzzer spends its time writing it.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  google::protobuf::SetLogHandler(nullptr);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const ms::ServiceLimits limits;
  const ms::ModelShape shape{.num_primitives = 8, .latent_dim = 256, .num_betas = 8, .model_version = "fuzz"};
  const void* bytes = data + 1;
  const int length = static_cast<int>(size - 1);
  switch (data[0] % 4) {
    case 0: {
      motionprior::v1::EncodeRequest request;
      if (!request.ParseFromArray(bytes, length)) return 0;
      (void)ms::BodyMotionFromProto(request.motion(), limits, "motion");
      (void)ms::EncodeOptionsFromProto(request, limits);
      break;
    }
    case 1: {
      motionprior::v1::DecodeRequest request;
      if (!request.ParseFromArray(bytes, length)) return 0;
      auto latents = ms::LatentsFromProto(request.latents(), shape, limits, "latents");
      if (!latents.ok()) return 0;
      auto timestamps = ms::DecodeTimestampsFromProto(request, *latents, limits);
      if (timestamps.ok()) (void)ms::CheckDecodeOutputs(request.outputs(), timestamps->size(0), 6890, limits, "outputs");
      break;
    }
    case 2: {
      motionprior::v1::SampleRequest request;
      if (!request.ParseFromArray(bytes, length)) return 0;
      auto options = ms::SampleOptionsFromProto(request, shape, limits);
      if (options.ok() && request.has_continue_from()) {
        (void)ms::ContinueOptionsFromProto(request, *options, limits);
        (void)ms::BodyMotionFromProto(request.continue_from(), limits, "continue_from");
      }
      break;
    }
    default: {
      motionprior::v1::CompleteRequest request;
      if (!request.ParseFromArray(bytes, length)) return 0;
      (void)ms::CheckCompleteRequest(ms::CompletionConfig(), &request);
      break;
    }
  }
  return 0;
}
