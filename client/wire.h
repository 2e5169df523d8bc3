// File: wire.h
//
// Plain client structs <-> motionprior.v1 messages (no validation: the
// server validates every field and names the bad one).
#ifndef MOTIONPRIOR_CLIENT_WIRE_H_
#define MOTIONPRIOR_CLIENT_WIRE_H_

#include "client/motionprior_client.h"
#include "motionprior/v1/motion_prior.pb.h"

namespace motionprior::client {

void ToProto(const FloatArray& in, v1::FloatArray* out);
FloatArray FromProto(const v1::FloatArray& in);
v1::RotationFormat ToProto(RotationFormat format);
RotationFormat FromProto(v1::RotationFormat format);
void ToProto(const PoseSequence& in, v1::PoseSequence* out);
PoseSequence FromProto(const v1::PoseSequence& in);
void ToProto(const Latents& in, v1::Latents* out);
Latents FromProto(const v1::Latents& in);
void ToProto(const DecodeOutputs& in, v1::DecodeOutputs* out);
DecodedMotion FromProto(const v1::DecodedMotion& in);
ModelInfo FromProto(const v1::ModelInfo& in);
EncodeReport FromProto(const v1::EncodeReport& in);
void ToProto(const PointCloudFrame& in, v1::PointCloudFrame* out);
void ToProto(const CompletionOptions& in, v1::CompletionOptions* out);
v1::JobState ToProto(JobState state);
JobState FromProto(v1::JobState state);
v1::SamplePrior ToProto(SamplePrior prior);
SamplePrior FromProto(v1::SamplePrior prior);
Job FromProto(const v1::Job& in);
CompletionInfo FromProto(const v1::CompletionInfo& in);

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_WIRE_H_
