// End-to-end tests of motionprior-server's service: a real gRPC server on an
// ephemeral loopback port, the real client library, a real (tiny, trained)
// checkpoint. Answers are compared with core's MotionPriorRuntime.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <grpcpp/create_channel.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "client/motionprior_client.h"
#include "core/geometry/rotations.h"
#include "core/model/prior_runtime.h"
#include "core/util/status_macros.h"
#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "server/server.h"
#include "tests/server/raw_call.h"
#include "tests/support/test_support.h"
#include "tests/support/tiny_prior.h"
#include "tools/support/client_motion.h"

namespace motionprior {
namespace {

namespace cl = ::motionprior::client;

using tools::ToClientArray;
using tools::ToPoseSequence;
using tools::ToTensor;

cl::Latents ToClientLatents(const model::Latents& l) {
  cl::Latents c;
  c.z = ToClientArray(l.z);
  c.betas = ToClientArray(l.betas).values;
  c.origin_m = ToClientArray(l.origin).values;
  c.duration_s = l.duration;
  c.start_time_s = l.start_time;
  c.heading_rad = l.heading;
  return c;
}

double MaxAbsDiff(const at::Tensor& a, const at::Tensor& b) {
  EXPECT_EQ(a.sizes(), b.sizes());
  if (a.sizes() != b.sizes()) return 1e9;
  return (a.to(at::kDouble) - b.to(at::kDouble)).abs().max().item<double>();
}

class ServiceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    auto files = testing::WriteTinyPrior(dir_->path());
    ASSERT_TRUE(files.ok()) << files.status();
    files_ = *files;
    auto reference = model::MotionPriorRuntime::Load({.checkpoint = files_.checkpoint, .body_model = files_.body_model});
    ASSERT_TRUE(reference.ok()) << reference.status();
    reference_ = reference->release();
    server::ServerConfig config;
    config.address = "127.0.0.1:0";
    config.checkpoint = files_.checkpoint;
    config.body_model = files_.body_model;
    config.log_level = "warn";
    config.limits.max_frames = 2000;
    config.limits.max_timestamps = 4000;  // As many as 4 MiB holds with joints.
    config.limits.max_vertices = 50000;
    config.limits.max_message_bytes = 4 << 20;
    config.limits.max_sample_count = 8;
    // The plain encoder, so answers compare with core's Encode (the default
    // refinement has its own test below).
    config.limits.default_refine_iterations = 0;
    limits_ = config.limits;
    auto server = server::MotionPriorServer::Start(config);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
    // The server gets its own runtime, loaded from the files like in production.
    auto served = model::MotionPriorRuntime::Load({.checkpoint = files_.checkpoint, .body_model = files_.body_model});
    ASSERT_TRUE(served.ok()) << served.status();
    server_->SetModel(std::shared_ptr<const model::MotionPriorRuntime>(std::move(*served)));
  }
  static void TearDownTestSuite() {
    delete server_;
    delete reference_;
    delete dir_;
  }

  static std::unique_ptr<cl::MotionPriorClient> NewClient(int attempts = 3) {
    cl::ClientOptions options;
    options.target = "127.0.0.1:" + std::to_string(server_->port());
    options.max_attempts = attempts;
    options.timeout_s = 20;
    auto client = cl::MotionPriorClient::Connect(options);
    EXPECT_TRUE(client.ok()) << client.status();
    return std::move(*client);
  }

  static testing::TempDir* dir_;
  static testing::TinyPriorFiles files_;
  static model::MotionPriorRuntime* reference_;
  static server::MotionPriorServer* server_;
  static server::ServiceLimits limits_;
};

testing::TempDir* ServiceTest::dir_ = nullptr;
testing::TinyPriorFiles ServiceTest::files_;
model::MotionPriorRuntime* ServiceTest::reference_ = nullptr;
server::MotionPriorServer* ServiceTest::server_ = nullptr;
server::ServiceLimits ServiceTest::limits_;

TEST_F(ServiceTest, HealthIsServingAndModelInfoDescribesTheCheckpoint) {
  auto client = NewClient();
  EXPECT_EQ(*client->Health(""), cl::HealthStatus::kServing);
  EXPECT_EQ(*client->Health(server::kServiceName), cl::HealthStatus::kServing);
  EXPECT_EQ(*client->Health("no.such.Service"), cl::HealthStatus::kServiceUnknown);
  absl::StatusOr<cl::ModelInfo> info = client->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->model_version, "test-tiny-1");
  EXPECT_EQ(info->num_primitives, 4);
  EXPECT_EQ(info->latent_dim, 16);
  EXPECT_EQ(info->num_betas, 4);
  ASSERT_EQ(info->pose_joint_names.size(), 20u);
  EXPECT_EQ(info->pose_joint_names[0], "pelvis");
  EXPECT_EQ(info->output_joint_names.size(), 22u);
  EXPECT_EQ(info->body_model.num_vertices, 24 * 8);
  EXPECT_EQ(info->limits.max_frames, 2000);
  EXPECT_EQ(info->limits.max_message_bytes, 4 << 20);
  EXPECT_EQ(info->training_step, 5);
}

grpc::Status RawUnaryCall(int port, const std::string& method, const std::string& bytes) {
  return testing::RawCall(port, method, {bytes});
}

// Bytes gRPC cannot parse as the request are the caller's mistake, said so
// (gRPC's own answer is INTERNAL with no message).
TEST_F(ServiceTest, UnparsableRequestsAreInvalidArgumentSayingWhy) {
  // GetJobRequest {job_id (field 1) = "\xff\xfe"}: a proto3 string with invalid UTF-8.
  const grpc::Status bad_utf8 =
      RawUnaryCall(server_->port(), "/motionprior.v1.MotionCompletion/GetJob", std::string("\x0a\x02\xff\xfe", 4));
  EXPECT_EQ(bad_utf8.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << bad_utf8.error_message();
  EXPECT_NE(bad_utf8.error_message().find("invalid UTF-8"), std::string::npos) << bad_utf8.error_message();
  // Not a protobuf message at all (a truncated length-delimited field).
  const grpc::Status garbage = RawUnaryCall(server_->port(), "/motionprior.v1.MotionPrior/Encode", "\x0a\x7f\x01");
  EXPECT_EQ(garbage.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << garbage.error_message();
  EXPECT_NE(garbage.error_message().find("motionprior.v1.MotionPrior/Encode"), std::string::npos)
      << garbage.error_message();
  // A parsable request still gets the handler's answer.
  const grpc::Status empty = RawUnaryCall(server_->port(), "/motionprior.v1.MotionPrior/Encode", "");
  EXPECT_EQ(empty.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(empty.error_message().find("motion: missing"), std::string::npos) << empty.error_message();
}

// Reflection (v1 and v1alpha alike) lists this server's services and shows
// their files and imports, the health service's included, but none of the
// other descriptors linked into the binary (libtorch's caffe2 protos).
template <typename Reflection, typename Request, typename Response>
void ExpectReflectionShowsItsOwnFilesOnly(int port) {
  auto channel = grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
  auto stub = Reflection::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto stream = stub->ServerReflectionInfo(&context);
  auto ask = [&stream](const Request& request) {
    Response response;
    EXPECT_TRUE(stream->Write(request));
    EXPECT_TRUE(stream->Read(&response));
    return response;
  };
  auto file_names = [](const Response& response) {
    std::vector<std::string> names;
    for (const std::string& bytes : response.file_descriptor_response().file_descriptor_proto()) {
      google::protobuf::FileDescriptorProto file;
      EXPECT_TRUE(file.ParseFromString(bytes));
      names.push_back(file.name());
    }
    return names;
  };

  Request list;
  list.set_list_services("");
  const Response listed = ask(list);
  std::vector<std::string> services;
  for (const auto& service : listed.list_services_response().service()) services.push_back(service.name());
  EXPECT_EQ(services, (std::vector<std::string>{"grpc.health.v1.Health", "grpc.reflection.v1.ServerReflection",
                                                "grpc.reflection.v1alpha.ServerReflection",
                                                "motionprior.v1.MotionCompletion", "motionprior.v1.MotionPrior"}));

  Request health;
  health.set_file_containing_symbol("grpc.health.v1.Health.Check");
  EXPECT_EQ(file_names(ask(health)), std::vector<std::string>{"grpc/health/v1/health.proto"});

  Request ours;
  ours.set_file_containing_symbol("motionprior.v1.EncodeRequest");
  const std::vector<std::string> files = file_names(ask(ours));
  ASSERT_FALSE(files.empty());
  EXPECT_EQ(files[0], "motionprior/v1/motion_prior.proto");

  // In the binary (libtorch registers it), yet not shown.
  const std::string caffe2 = "caffe2/proto/caffe2.proto";
  EXPECT_NE(google::protobuf::DescriptorPool::generated_pool()->FindFileByName(caffe2), nullptr);
  Request foreign;
  foreign.set_file_by_filename(caffe2);
  Response refused = ask(foreign);
  EXPECT_EQ(refused.error_response().error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(refused.error_response().error_message().find(caffe2), std::string::npos);
  foreign.set_file_containing_symbol("caffe2.NetDef");
  EXPECT_EQ(ask(foreign).error_response().error_code(), grpc::StatusCode::NOT_FOUND);

  stream->WritesDone();
  const grpc::Status status = stream->Finish();
  EXPECT_TRUE(status.ok()) << status.error_message();
}

TEST_F(ServiceTest, ReflectionShowsItsOwnServicesAndFilesOnly) {
  ExpectReflectionShowsItsOwnFilesOnly<grpc::reflection::v1::ServerReflection,
                                       grpc::reflection::v1::ServerReflectionRequest,
                                       grpc::reflection::v1::ServerReflectionResponse>(server_->port());
  ExpectReflectionShowsItsOwnFilesOnly<grpc::reflection::v1alpha::ServerReflection,
                                       grpc::reflection::v1alpha::ServerReflectionRequest,
                                       grpc::reflection::v1alpha::ServerReflectionResponse>(server_->port());
}

TEST_F(ServiceTest, EncodeDecodeRoundTripMatchesCore) {
  auto client = NewClient();
  const motion::BodyMotion m = testing::MakeTestMotion(60, 30.0, 11);
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(m));
  ASSERT_TRUE(latents.ok()) << latents.status();
  absl::StatusOr<model::Latents> expected = reference_->Encode(m);
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxAbsDiff(ToTensor(latents->z), expected->z), 1e-5);
  EXPECT_LT(MaxAbsDiff(ToTensor(latents->mu), expected->mu), 1e-5);
  EXPECT_LT(MaxAbsDiff(ToTensor(latents->sigma), expected->sigma), 1e-5);
  EXPECT_NEAR(latents->duration_s, expected->duration, 1e-6);
  EXPECT_NEAR(latents->start_time_s, expected->start_time, 1e-9);
  EXPECT_NEAR(latents->heading_rad, expected->heading, 1e-9);
  EXPECT_EQ(latents->model_version, "test-tiny-1");
  ASSERT_EQ(latents->origin_m.size(), 3u);

  std::vector<double> timestamps(latents->duration_s > 0 ? 60 : 0);
  for (int i = 0; i < 60; ++i) timestamps[i] = m.timestamps[i].item<double>();
  absl::StatusOr<cl::DecodedMotion> decoded = client->Decode(*latents, timestamps, {.joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  absl::StatusOr<model::DecodedMotion> core_decoded =
      reference_->Decode(*expected, m.timestamps, {.joints = true});
  ASSERT_TRUE(core_decoded.ok()) << core_decoded.status();
  EXPECT_LT(MaxAbsDiff(ToTensor(decoded->motion.rotations), core_decoded->motion.rotations), 1e-5);
  EXPECT_LT(MaxAbsDiff(ToTensor(decoded->motion.translation_m), core_decoded->motion.translation), 1e-5);
  EXPECT_LT(MaxAbsDiff(ToTensor(decoded->joints_m), core_decoded->joints), 1e-5);
  EXPECT_EQ(decoded->motion.timestamps_s.size(), 60u);
  EXPECT_TRUE(decoded->vertices_m.values.empty());
}

TEST_F(ServiceTest, ALongMotionIsEncodedFromEvenlySpacedFramesLikeCore) {
  auto client = NewClient();
  // As many frames as the server takes: the encoder sees kEncoderFrames of them.
  const motion::BodyMotion m = testing::MakeTestMotion(limits_.max_frames, 100.0, 21);
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(m));
  ASSERT_TRUE(latents.ok()) << latents.status();
  absl::StatusOr<model::Latents> expected =
      reference_->Encode(motion::EvenlySpacedFrames(m, model::kEncoderFrames));
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxAbsDiff(ToTensor(latents->mu), expected->mu), 1e-5);
  EXPECT_NEAR(latents->duration_s, m.duration(), 1e-4) << "the ends are kept";
  EXPECT_NEAR(latents->start_time_s, m.timestamps[0].item<double>(), 1e-9);
}

TEST_F(ServiceTest, DecodeAtTheAdvertisedTimestampLimitFitsTheMessageLimit) {
  auto client = NewClient();
  auto info = client->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(testing::MakeTestMotion(60, 30.0, 22)));
  ASSERT_TRUE(latents.ok()) << latents.status();
  const int64_t n = info->limits.max_timestamps;
  std::vector<double> timestamps(n);
  for (int64_t i = 0; i < n; ++i) timestamps[i] = latents->start_time_s + latents->duration_s * i / (n - 1.0);
  // The largest poses-and-joints answer: 9 numbers per rotation.
  absl::StatusOr<cl::DecodedMotion> decoded =
      client->Decode(*latents, timestamps, {.rotation_format = cl::RotationFormat::kMatrix, .joints = true});
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(static_cast<int64_t>(decoded->motion.timestamps_s.size()), n);
  EXPECT_EQ(static_cast<int64_t>(decoded->joints_m.values.size()), n * 22 * 3);
}

TEST_F(ServiceTest, EncodeWithRefinementMatchesCoreAndReportsItsGain) {
  auto client = NewClient();
  const motion::BodyMotion m = testing::MakeTestMotion(60, 30.0, 12);
  absl::StatusOr<cl::EncodeResult> refined = client->Encode(ToPoseSequence(m), cl::EncodeRefinement{15, 0});
  ASSERT_TRUE(refined.ok()) << refined.status();
  const cl::EncodeReport& r = refined->report;
  EXPECT_EQ(r.refine_iterations, 15);
  EXPECT_EQ(r.stop_reason, "iterations");
  EXPECT_LT(r.loss_after, r.loss_before);
  EXPECT_LT(r.mpjpe_after_mm, r.mpjpe_before_mm);
  EXPECT_GT(r.refine_milliseconds, 0);
  model::EncodeReport core_report;
  absl::StatusOr<model::Latents> expected = reference_->Encode(m, {.refine_iterations = 15}, &core_report);
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxAbsDiff(ToTensor(refined->latents.z), expected->z), 1e-4);
  EXPECT_LT(MaxAbsDiff(ToTensor(refined->latents.mu), expected->mu), 1e-5) << "mu stays the encoder's";
  EXPECT_GT(MaxAbsDiff(ToTensor(refined->latents.z), expected->mu), 1e-4) << "z moved";
  EXPECT_NEAR(r.mpjpe_after_mm, core_report.mpjpe_after_mm, 1e-2);

  // A zero budget (and the server's default of 0) is the plain encoder; so is the old call.
  absl::StatusOr<cl::EncodeResult> plain = client->Encode(ToPoseSequence(m), cl::EncodeRefinement{});
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->report.refine_iterations, 0);
  EXPECT_EQ(plain->report.stop_reason, "no budget");
  EXPECT_LT(MaxAbsDiff(ToTensor(plain->latents.z), expected->mu), 1e-5);

  // A time budget stops the refinement early, and so does the call's deadline.
  absl::StatusOr<cl::EncodeResult> timed = client->Encode(ToPoseSequence(m), cl::EncodeRefinement{1000, 40});
  ASSERT_TRUE(timed.ok()) << timed.status();
  EXPECT_EQ(timed->report.stop_reason, "time");
  EXPECT_LT(timed->report.refine_iterations, 1000);
  EXPECT_LT(timed->report.refine_milliseconds, 40 + 500);
  cl::CallOptions call;
  call.timeout_s = 0.5;
  absl::StatusOr<cl::EncodeResult> bounded = client->Encode(ToPoseSequence(m), cl::EncodeRefinement{1000, 0}, call);
  ASSERT_TRUE(bounded.ok()) << "the refinement must end before the deadline: " << bounded.status();
  EXPECT_EQ(bounded->report.stop_reason, "time");
}

TEST_F(ServiceTest, EncodeAcceptsAxisAngleAndMatrices) {
  auto client = NewClient();
  const motion::BodyMotion m = testing::MakeTestMotion(45, 30.0, 12);
  absl::StatusOr<cl::Latents> six_d = client->Encode(ToPoseSequence(m));
  ASSERT_TRUE(six_d.ok()) << six_d.status();
  const at::Tensor matrices = geometry::SixDToMatrix(m.rotations);
  cl::PoseSequence as_matrix = ToPoseSequence(m);
  as_matrix.rotation_format = cl::RotationFormat::kMatrix;
  as_matrix.rotations = ToClientArray(matrices);
  cl::PoseSequence as_axis_angle = ToPoseSequence(m);
  as_axis_angle.rotation_format = cl::RotationFormat::kAxisAngle;
  as_axis_angle.rotations = ToClientArray(geometry::MatrixToAxisAngle(matrices));
  for (const cl::PoseSequence& s : {as_matrix, as_axis_angle}) {
    absl::StatusOr<cl::Latents> l = client->Encode(s);
    ASSERT_TRUE(l.ok()) << l.status();
    EXPECT_LT(MaxAbsDiff(ToTensor(l->z), ToTensor(six_d->z)), 1e-4) << cl::RotationFormatName(s.rotation_format);
  }
}

TEST_F(ServiceTest, DecodeAtNonUniformTimestampsMatchesCoreInEveryFormat) {
  auto client = NewClient();
  const motion::BodyMotion m = testing::MakeTestMotion(50, 25.0, 13);
  absl::StatusOr<model::Latents> core_latents = reference_->Encode(m);
  ASSERT_TRUE(core_latents.ok());
  // Irregular, with a repeat and extrapolation on both sides of the clip.
  const std::vector<double> timestamps = {-0.3, 0.0, 0.013, 0.2, 0.2, 0.77, 1.01, 1.5, 1.96, 2.4};
  const at::Tensor t = torch::tensor(timestamps, torch::kDouble);
  absl::StatusOr<model::DecodedMotion> expected = reference_->Decode(*core_latents, t, {.joints = true, .vertices = true});
  ASSERT_TRUE(expected.ok()) << expected.status();
  const at::Tensor expected_matrix = geometry::SixDToMatrix(expected->motion.rotations);
  for (cl::RotationFormat format : {cl::RotationFormat::kSixD, cl::RotationFormat::kMatrix,
                                    cl::RotationFormat::kAxisAngle}) {
    absl::StatusOr<cl::DecodedMotion> d = client->Decode(
        ToClientLatents(*core_latents), timestamps, {.rotation_format = format, .joints = true, .vertices = true});
    ASSERT_TRUE(d.ok()) << d.status();
    EXPECT_EQ(d->motion.timestamps_s, timestamps);
    EXPECT_EQ(d->motion.rotation_format, format);
    const at::Tensor r = ToTensor(d->motion.rotations);
    if (format == cl::RotationFormat::kSixD) {
      EXPECT_LT(MaxAbsDiff(r, expected->motion.rotations), 1e-5);
    } else if (format == cl::RotationFormat::kMatrix) {
      EXPECT_LT(MaxAbsDiff(r, expected_matrix), 1e-5);
    } else {
      EXPECT_LT(MaxAbsDiff(geometry::AxisAngleToMatrix(r), expected_matrix), 1e-4);
    }
    EXPECT_LT(MaxAbsDiff(ToTensor(d->joints_m), expected->joints), 1e-5);
    EXPECT_LT(MaxAbsDiff(ToTensor(d->vertices_m), expected->vertices), 1e-5);
  }
}

TEST_F(ServiceTest, DecodeAtFpsCoversTheClipAndWritesBvh) {
  auto client = NewClient();
  const motion::BodyMotion m = testing::MakeTestMotion(31, 30.0, 14);  // 1 s
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(m));
  ASSERT_TRUE(latents.ok());
  absl::StatusOr<cl::DecodedMotion> d = client->DecodeAtFps(*latents, 10.0, {.bvh = true});
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->motion.timestamps_s.size(), 11u);
  EXPECT_NEAR(d->motion.timestamps_s.front(), latents->start_time_s, 1e-9);
  EXPECT_NEAR(d->motion.timestamps_s.back(), latents->start_time_s + 1.0, 1e-6);
  EXPECT_EQ(d->motion.rotations.shape, (std::vector<int64_t>{11, 20, 6}));
  EXPECT_EQ(d->bvh.rfind("HIERARCHY", 0), 0u);
  EXPECT_NE(d->bvh.find("Frames: 11"), std::string::npos);
}

TEST_F(ServiceTest, SampleIsReproducibleAndMatchesCore) {
  auto client = NewClient();
  cl::SampleRequest request;
  request.count = 3;
  request.duration_s = 2.0;
  request.seed = 42;
  request.decode_fps = 5.0;
  request.decode_outputs.joints = true;
  absl::StatusOr<cl::SampleResult> a = client->Sample(request);
  absl::StatusOr<cl::SampleResult> b = client->Sample(request);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok());
  ASSERT_EQ(a->latents.size(), 3u);
  ASSERT_EQ(a->decoded.size(), 3u);
  auto expected = reference_->Sample({.count = 3, .duration = 2.0, .seed = 42});
  ASSERT_TRUE(expected.ok());
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a->latents[i].z.values, b->latents[i].z.values);
    EXPECT_LT(MaxAbsDiff(ToTensor(a->latents[i].z), (*expected)[i].z), 1e-6)
        << "sample " << i << ": " << a->latents[i].z.values[0] << " vs " << (*expected)[i].z[0][0].item<float>()
        << " / " << (*expected)[0].z[0][0].item<float>() << " " << (*expected)[1].z[0][0].item<float>();
    EXPECT_EQ(a->decoded[i].motion.timestamps_s.size(), 11u);
    EXPECT_EQ(a->decoded[i].joints_m.shape, (std::vector<int64_t>{11, 22, 3}));
  }
  EXPECT_NE(a->latents[0].z.values, a->latents[1].z.values);
  request.seed = 43;
  EXPECT_NE(client->Sample(request)->latents[0].z.values, a->latents[0].z.values);
}

TEST_F(ServiceTest, ThirtyTwoConcurrentClientsGetIdenticalAnswers) {
  const motion::BodyMotion m = testing::MakeTestMotion(40, 30.0, 15);
  auto first = NewClient();
  absl::StatusOr<cl::Latents> latents = first->Encode(ToPoseSequence(m));
  ASSERT_TRUE(latents.ok());
  std::vector<double> timestamps;
  for (int i = 0; i < 30; ++i) timestamps.push_back(i / 30.0);
  absl::StatusOr<cl::DecodedMotion> expected = first->Decode(*latents, timestamps, {.joints = true});
  ASSERT_TRUE(expected.ok());
  constexpr int kClients = 32, kCalls = 100;
  std::atomic<int> ok{0}, identical{0};
  std::vector<std::string> errors(kClients);
  std::vector<std::thread> threads;
  for (int c = 0; c < kClients; ++c) {
    threads.emplace_back([&, c] {
      auto client = NewClient();
      for (int i = 0; i < kCalls; ++i) {
        // Mix Decode and Encode: both must be deterministic under load.
        if (i % 10 == 9) {
          absl::StatusOr<cl::Latents> l = client->Encode(ToPoseSequence(m));
          if (!l.ok()) { errors[c] = l.status().ToString(); continue; }
          ++ok;
          if (l->z.values == latents->z.values) ++identical;
          continue;
        }
        absl::StatusOr<cl::DecodedMotion> d = client->Decode(*latents, timestamps, {.joints = true});
        if (!d.ok()) { errors[c] = d.status().ToString(); continue; }
        ++ok;
        if (d->motion.rotations.values == expected->motion.rotations.values &&
            d->joints_m.values == expected->joints_m.values &&
            d->motion.translation_m.values == expected->motion.translation_m.values) {
          ++identical;
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int c = 0; c < kClients; ++c) EXPECT_EQ(errors[c], "") << "client " << c;
  EXPECT_EQ(ok.load(), kClients * kCalls);
  EXPECT_EQ(identical.load(), kClients * kCalls);
}

// Concurrent Decodes of different motions and sizes (1 to 1,000 timestamps,
// with and without joints, every rotation format), with bad requests among
// them: every good call gets, to the last bit, the answer it gets alone, and
// every bad one fails alone with a message naming its field.
TEST_F(ServiceTest, ConcurrentMixedDecodesMatchSequentialOnesAndBadOnesFailAlone) {
  auto first = NewClient();
  struct Call {
    cl::Latents latents;
    std::vector<double> timestamps;
    cl::DecodeOutputs outputs;
    std::string bad_field;  // Empty for a good call.
    absl::StatusOr<cl::DecodedMotion> expected = absl::UnknownError("not run");
  };
  std::vector<Call> calls;
  const int sizes[] = {1, 7, 31, 250, 1000};
  const cl::RotationFormat formats[] = {cl::RotationFormat::kSixD, cl::RotationFormat::kMatrix,
                                        cl::RotationFormat::kAxisAngle};
  for (int motion = 0; motion < 3; ++motion) {
    absl::StatusOr<cl::Latents> latents =
        first->Encode(ToPoseSequence(testing::MakeTestMotion(30 + 20 * motion, 30.0, 40 + motion)));
    ASSERT_TRUE(latents.ok()) << latents.status();
    for (int k = 0; k < 5; ++k) {
      Call c;
      c.latents = *latents;
      for (int i = 0; i < sizes[k]; ++i) c.timestamps.push_back(latents->start_time_s + 0.9 * i * i / (sizes[k] * sizes[k]));
      c.outputs.joints = (k + motion) % 2 == 0;
      c.outputs.rotation_format = formats[(k + motion) % 3];
      calls.push_back(c);
    }
  }
  Call nan_z = calls[2];
  nan_z.latents.z.values[5] = NAN;
  nan_z.bad_field = "latents.z";
  Call unsorted = calls[3];
  std::swap(unsorted.timestamps[10], unsorted.timestamps[20]);
  unsorted.bad_field = "timestamps_s[11]";
  calls.push_back(nan_z);
  calls.push_back(unsorted);
  for (Call& c : calls) {
    c.expected = first->Decode(c.latents, c.timestamps, c.outputs);
    ASSERT_EQ(c.expected.ok(), c.bad_field.empty()) << c.expected.status();
  }

  constexpr int kClients = 12, kCallsEach = 20;
  std::vector<std::string> failures(kClients);
  std::vector<std::thread> threads;
  for (int t = 0; t < kClients; ++t) {
    threads.emplace_back([&, t] {
      auto client = NewClient();
      for (int i = 0; i < kCallsEach && failures[t].empty(); ++i) {
        const Call& c = calls[(t * 7 + i) % calls.size()];
        absl::StatusOr<cl::DecodedMotion> d = client->Decode(c.latents, c.timestamps, c.outputs);
        if (!c.bad_field.empty()) {
          if (d.ok() || d.status().code() != absl::StatusCode::kInvalidArgument ||
              d.status().message().find(c.bad_field) == std::string::npos) {
            failures[t] = "bad call " + c.bad_field + " answered " + d.status().ToString();
          }
          continue;
        }
        if (!d.ok()) {
          failures[t] = d.status().ToString();
        } else if (d->motion.rotations.values != c.expected->motion.rotations.values ||
                   d->motion.translation_m.values != c.expected->motion.translation_m.values ||
                   d->joints_m.values != c.expected->joints_m.values) {
          failures[t] = "call of " + std::to_string(c.timestamps.size()) + " timestamps differs from its answer alone";
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int t = 0; t < kClients; ++t) EXPECT_EQ(failures[t], "") << "client " << t;
}

// Bad input: the right code, a message naming the field, and the server keeps serving.
struct BadCase {
  std::string what;
  absl::StatusCode code;
  std::string field;  // Must appear in the message.
};

class BadInputTest : public ServiceTest {
 protected:
  void Expect(const absl::Status& status, const BadCase& c) {
    EXPECT_EQ(status.code(), c.code) << c.what << ": " << status;
    EXPECT_NE(std::string(status.message()).find(c.field), std::string::npos)
        << c.what << ": message \"" << status.message() << "\" does not name " << c.field;
  }
  void TearDown() override {
    auto client = NewClient();
    EXPECT_EQ(*client->Health(server::kServiceName), cl::HealthStatus::kServing);
    EXPECT_TRUE(client->Encode(ToPoseSequence(testing::MakeTestMotion(20, 30.0, 1))).ok());
  }
};

TEST_F(BadInputTest, EncodeRejectsBadMotions) {
  auto client = NewClient();
  const cl::PoseSequence good = ToPoseSequence(testing::MakeTestMotion(30, 30.0, 2));
  auto with = [&](auto mutate) {
    cl::PoseSequence s = good;
    mutate(s);
    return client->Encode(s).status();
  };
  const absl::StatusCode kInvalid = absl::StatusCode::kInvalidArgument;
  Expect(with([](cl::PoseSequence& s) { s.rotations.values[40] = NAN; }),
         {"NaN rotation", kInvalid, "motion.rotations.values[40]"});
  Expect(with([](cl::PoseSequence& s) { s.translation_m.values[5] = INFINITY; }),
         {"infinite translation", kInvalid, "motion.translation_m.values[5]"});
  Expect(with([](cl::PoseSequence& s) { s.timestamps_s[3] = NAN; }), {"NaN time", kInvalid, "motion.timestamps_s[3]"});
  Expect(with([](cl::PoseSequence& s) { s = {}; }), {"empty", kInvalid, "motion.timestamps_s"});
  Expect(with([](cl::PoseSequence& s) { s.timestamps_s.pop_back(); }),
         {"fewer timestamps than frames", kInvalid, "motion.translation_m.shape"});
  Expect(with([](cl::PoseSequence& s) {
           s.translation_m.shape[0] -= 1;
           s.translation_m.values.resize(s.translation_m.values.size() - 3);
         }),
         {"fewer translations", kInvalid, "motion.translation_m.shape"});
  Expect(with([](cl::PoseSequence& s) { s.rotations.values.pop_back(); }),
         {"values short of the shape", kInvalid, "motion.rotations.values"});
  Expect(with([](cl::PoseSequence& s) { std::swap(s.timestamps_s[4], s.timestamps_s[5]); }),
         {"unsorted", kInvalid, "motion.timestamps_s[5]"});
  Expect(with([](cl::PoseSequence& s) { s.rotations.shape = {30, 20, 3}; }),
         {"shape vs format", kInvalid, "motion.rotations.shape"});
  Expect(with([](cl::PoseSequence& s) {
           s.rotation_format = cl::RotationFormat::kMatrix;
           s.rotations.shape = {30, 20, 3, 3};
           s.rotations.values.assign(30 * 20 * 9, 0.5f);
         }),
         {"not rotation matrices", kInvalid, "motion.rotations: frame 0, joint 0 (pelvis)"});
  Expect(with([](cl::PoseSequence& s) { std::fill(s.rotations.values.begin(), s.rotations.values.begin() + 6, 0.f); }),
         {"degenerate 6D", kInvalid, "motion.rotations: frame 0, joint 0"});
  Expect(with([](cl::PoseSequence& s) { s.betas[1] = NAN; }), {"NaN betas", kInvalid, "motion.betas[1]"});
}

// Finite but extreme values used to pass and come back as all-NaN latents or
// poses in an OK answer (issue 18): each is now refused, naming the field.
TEST_F(BadInputTest, ExtremeFiniteValuesAreRefusedNotAnsweredWithNaN) {
  auto client = NewClient();
  const cl::PoseSequence good = ToPoseSequence(testing::MakeTestMotion(30, 30.0, 2));
  auto encode_with = [&](auto mutate) {
    cl::PoseSequence s = good;
    mutate(s);
    return client->Encode(s).status();
  };
  const absl::StatusCode kInvalid = absl::StatusCode::kInvalidArgument;
  Expect(encode_with([](cl::PoseSequence& s) {
           for (float& v : s.rotations.values) v *= 1e30f;
         }),
         {"6D x 1e30", kInvalid, "motion.rotations.values[0]"});
  Expect(encode_with([](cl::PoseSequence& s) { s.translation_m.values[4] = 3e38f; }),
         {"translation 3e38", kInvalid, "motion.translation_m.values[4]"});
  Expect(encode_with([](cl::PoseSequence& s) { s.betas[0] = 3e38f; }), {"betas 3e38", kInvalid, "motion.betas[0]"});
  Expect(encode_with([](cl::PoseSequence& s) {
           for (size_t i = 0; i < s.timestamps_s.size(); ++i) s.timestamps_s[i] = 1e-6 * i;
         }),
         {"a 30 us motion", kInvalid, "motion.timestamps_s: the motion spans"});

  absl::StatusOr<cl::Latents> latents = client->Encode(good);
  ASSERT_TRUE(latents.ok()) << latents.status();
  auto decode_with = [&](auto mutate) {
    cl::Latents l = *latents;
    mutate(l);
    return client->Decode(l, {0.0, 0.1}).status();
  };
  Expect(decode_with([](cl::Latents& l) { l.duration_s = 1e-300; }), {"duration 1e-300", kInvalid, "latents.duration_s"});
  Expect(decode_with([](cl::Latents& l) { l.heading_rad = 1e300; }), {"heading 1e300", kInvalid, "latents.heading_rad"});
  Expect(decode_with([](cl::Latents& l) { l.z.values[3] = 3e38f; }), {"z 3e38", kInvalid, "latents.z.values[3]"});
  Expect(decode_with([](cl::Latents& l) { l.betas[2] = 1e20f; }), {"betas 1e20", kInvalid, "latents.betas[2]"});
  Expect(decode_with([](cl::Latents& l) { l.origin_m[1] = 3e38f; }), {"origin 3e38", kInvalid, "latents.origin_m[1]"});
  // The largest accepted values still give finite poses.
  absl::StatusOr<cl::DecodedMotion> edge = [&] {
    cl::Latents l = *latents;
    l.heading_rad = 1e4;
    l.betas.assign(l.betas.size(), 10.0f);
    l.duration_s = 1e-3;
    return client->Decode(l, {0.0, 0.0005, 0.001});
  }();
  ASSERT_TRUE(edge.ok()) << edge.status();
  for (float v : edge->motion.rotations.values) ASSERT_TRUE(std::isfinite(v));
  for (float v : edge->motion.translation_m.values) ASSERT_TRUE(std::isfinite(v));
}

TEST_F(BadInputTest, EncodeEnforcesLimits) {
  auto client = NewClient();
  const cl::PoseSequence huge = ToPoseSequence(testing::MakeTestMotion(limits_.max_frames + 1, 100.0, 3));
  Expect(client->Encode(huge).status(),
         {"too many frames", absl::StatusCode::kResourceExhausted, "limits.max_frames"});
  // Over the message size: gRPC's own limit, RESOURCE_EXHAUSTED before the service runs.
  cl::PoseSequence bloated = ToPoseSequence(testing::MakeTestMotion(30, 30.0, 4));
  bloated.name.assign(5 << 20, 'x');
  const absl::Status s = client->Encode(bloated).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted) << s;
}

TEST_F(BadInputTest, EncodeRejectsBadRefinementBudgetsNamingTheField) {
  auto client = NewClient();
  const cl::PoseSequence good = ToPoseSequence(testing::MakeTestMotion(30, 30.0, 7));
  Expect(client->Encode(good, cl::EncodeRefinement{-1, 0}).status(),
         {"negative steps", absl::StatusCode::kInvalidArgument, "refinement.max_iterations"});
  Expect(client->Encode(good, cl::EncodeRefinement{limits_.max_refine_iterations + 1, 0}).status(),
         {"too many steps", absl::StatusCode::kResourceExhausted, "limits.max_refine_iterations"});
  Expect(client->Encode(good, cl::EncodeRefinement{5, -3}).status(),
         {"negative time", absl::StatusCode::kInvalidArgument, "refinement.max_milliseconds"});
  Expect(client->Encode(good, cl::EncodeRefinement{5, NAN}).status(),
         {"NaN time", absl::StatusCode::kInvalidArgument, "refinement.max_milliseconds"});
  Expect(client->Encode(good, cl::EncodeRefinement{5, limits_.max_refine_milliseconds * 2}).status(),
         {"too long", absl::StatusCode::kResourceExhausted, "limits.max_refine_milliseconds"});
}

TEST_F(BadInputTest, DecodeRejectsBadLatentsAndTimestamps) {
  auto client = NewClient();
  absl::StatusOr<cl::Latents> good = client->Encode(ToPoseSequence(testing::MakeTestMotion(30, 30.0, 5)));
  ASSERT_TRUE(good.ok());
  const std::vector<double> ts = {0.0, 0.1, 0.2};
  auto with = [&](auto mutate, std::vector<double> t = {0.0, 0.1, 0.2}, cl::DecodeOutputs o = {}) {
    cl::Latents l = *good;
    mutate(l);
    return client->Decode(l, t, o).status();
  };
  auto none = [](cl::Latents&) {};
  const absl::StatusCode kInvalid = absl::StatusCode::kInvalidArgument;
  const absl::StatusCode kExhausted = absl::StatusCode::kResourceExhausted;
  Expect(with([](cl::Latents& l) { l.z.values[7] = NAN; }), {"NaN z", kInvalid, "latents.z.values[7]"});
  Expect(with([](cl::Latents& l) { l.z.shape = {4, 17}; }), {"wrong D", kInvalid, "latents.z.shape: expected [4, 16]"});
  Expect(with([](cl::Latents& l) { l.z = {}; }), {"no z", kInvalid, "latents.z.shape"});
  Expect(with([](cl::Latents& l) { l.betas.push_back(0.f); }), {"wrong S", kInvalid, "latents.betas"});
  Expect(with([](cl::Latents& l) { l.origin_m.pop_back(); }), {"short origin", kInvalid, "latents.origin_m"});
  Expect(with([](cl::Latents& l) { l.model_version = "other-model"; }),
         {"other model", absl::StatusCode::kFailedPrecondition, "latents.model_version"});
  Expect(with([](cl::Latents& l) { l.duration_s = 0; }), {"zero duration", kInvalid, "latents.duration_s"});
  Expect(with([](cl::Latents& l) { l.duration_s = NAN; }), {"NaN duration", kInvalid, "latents.duration_s"});
  Expect(with(none, {0.0, 0.2, 0.1}), {"unsorted", kInvalid, "timestamps_s[2]"});
  Expect(with(none, {0.0, NAN}), {"NaN time", kInvalid, "timestamps_s[1]"});
  Expect(with(none, {}), {"no timestamps", kInvalid, "timestamps_s"});
  Expect(with(none, std::vector<double>(limits_.max_timestamps + 1, 0.5)),
         {"too many timestamps", kExhausted, "limits.max_timestamps"});
  Expect(with(none, {0.0, 1e6}), {"far extrapolation", kExhausted, "limits.max_duration_s"});
  Expect(with(none, std::vector<double>(1000, 0.5), {.vertices = true}),
         {"too many vertices", kExhausted, "outputs.vertices"});
  Expect(client->DecodeAtFps(*good, 1e6).status(), {"huge fps grid", kExhausted, "fps"});
  Expect(client->DecodeAtFps(*good, -3).status(), {"negative fps", kInvalid, "fps"});
  (void)ts;
}

cl::SampleRequest MakeSample(int count, double duration_s = 4.0, std::optional<double> temperature = std::nullopt,
                             double decode_fps = 0.0) {
  cl::SampleRequest r;
  r.count = count;
  r.duration_s = duration_s;
  r.temperature = temperature;
  r.decode_fps = decode_fps;
  return r;
}

TEST_F(BadInputTest, SampleRejectsBadRequests) {
  auto client = NewClient();
  const absl::StatusCode kInvalid = absl::StatusCode::kInvalidArgument;
  Expect(client->Sample(MakeSample(0)).status(), {"count 0", kInvalid, "count"});
  Expect(client->Sample(MakeSample(100)).status(), {"count over", absl::StatusCode::kResourceExhausted, "count"});
  Expect(client->Sample(MakeSample(1, -1)).status(), {"negative duration", kInvalid, "duration_s"});
  Expect(client->Sample(MakeSample(1, 4.0, -2.0)).status(), {"negative temperature", kInvalid, "temperature"});
  Expect(client->Sample(MakeSample(1, 4.0, std::nullopt, -30)).status(), {"negative fps", kInvalid, "decode_fps"});
}

TEST_F(BadInputTest, ExpiredDeadlineIsDeadlineExceeded) {
  auto client = NewClient();
  cl::CallOptions call;
  call.timeout_s = 1e-6;
  // gRPC keeps deadlines to the millisecond, and a warm channel answers a
  // 30-frame Encode within one: a 1,500-frame Encode takes longer than that.
  absl::Status s = client->Encode(ToPoseSequence(testing::MakeTestMotion(1500, 30.0, 6)), call).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kDeadlineExceeded) << s;
}

TEST(ServerLifecycleTest, NotServingUntilTheModelIsSetThenServingThenStopped) {
  testing::TempDir dir;
  auto files = testing::WriteTinyPrior(dir.path(), 0);
  ASSERT_TRUE(files.ok()) << files.status();
  server::ServerConfig config;
  config.address = "127.0.0.1:0";
  config.checkpoint = files->checkpoint;
  config.body_model = files->body_model;
  auto server = server::MotionPriorServer::Start(config);
  ASSERT_TRUE(server.ok()) << server.status();
  cl::ClientOptions options;
  options.target = "127.0.0.1:" + std::to_string((*server)->port());
  options.max_attempts = 1;
  auto client = cl::MotionPriorClient::Connect(options);
  ASSERT_TRUE(client.ok());
  EXPECT_EQ(*(*client)->Health(""), cl::HealthStatus::kNotServing);
  EXPECT_EQ(*(*client)->Health(server::kServiceName), cl::HealthStatus::kNotServing);
  const absl::Status loading = (*client)->GetModelInfo().status();
  EXPECT_EQ(loading.code(), absl::StatusCode::kUnavailable) << loading;
  // A patient client retries UNAVAILABLE with backoff and gets through once the model is there.
  cl::ClientOptions patient_options = options;
  patient_options.max_attempts = 50;
  patient_options.initial_backoff_s = 0.02;
  patient_options.max_backoff_s = 0.1;
  auto patient = cl::MotionPriorClient::Connect(patient_options);
  ASSERT_TRUE(patient.ok());
  absl::StatusOr<cl::ModelInfo> patient_info = absl::UnknownError("not called");
  std::thread waiting([&] { patient_info = (*patient)->GetModelInfo(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto runtime = model::MotionPriorRuntime::Load({.checkpoint = files->checkpoint, .body_model = files->body_model});
  ASSERT_TRUE(runtime.ok());
  (*server)->SetModel(std::shared_ptr<const model::MotionPriorRuntime>(std::move(*runtime)));
  waiting.join();
  EXPECT_TRUE(patient_info.ok()) << patient_info.status();
  EXPECT_EQ(*(*client)->Health(server::kServiceName), cl::HealthStatus::kServing);
  EXPECT_TRUE((*client)->GetModelInfo().ok());
  (*server)->Shutdown(1.0);
  (*server)->Wait();
  EXPECT_FALSE((*client)->GetModelInfo().ok());
}

// One worker, many heavy calls with short deadlines: every call ends OK or
// DEADLINE_EXCEEDED (queued calls give up at their deadline instead of
// running late), and the server serves normally afterwards.
// A server of its own on a fresh tiny prior, for tests that need another
// configuration than ServiceTest's, and a client of it.
struct OwnServer {
  testing::TempDir dir;
  testing::TinyPriorFiles files;
  std::unique_ptr<server::MotionPriorServer> server;
  std::unique_ptr<cl::MotionPriorClient> client;
};

// With `with_sequence_prior`, the runtime also loads a tiny learned sequence
// prior trained for the tiny checkpoint.
absl::Status StartOwnServer(server::ServerConfig config, OwnServer* out, bool with_sequence_prior = false) {
  MP_ASSIGN_OR_RETURN(out->files, testing::WriteTinyPrior(out->dir.path(), 0));
  std::string sequence_prior;
  if (with_sequence_prior) {
    MP_ASSIGN_OR_RETURN(sequence_prior, testing::WriteTinySequencePrior(out->dir.path(), out->files));
  }
  config.address = "127.0.0.1:0";
  MP_ASSIGN_OR_RETURN(out->server, server::MotionPriorServer::Start(config));
  MP_ASSIGN_OR_RETURN(std::unique_ptr<model::MotionPriorRuntime> runtime,
                      model::MotionPriorRuntime::Load({.checkpoint = out->files.checkpoint,
                                                       .body_model = out->files.body_model,
                                                       .sequence_prior = sequence_prior}));
  out->server->SetModel(std::shared_ptr<const model::MotionPriorRuntime>(std::move(runtime)));
  cl::ClientOptions options;
  options.target = "127.0.0.1:" + std::to_string(out->server->port());
  MP_ASSIGN_OR_RETURN(out->client, cl::MotionPriorClient::Connect(options));
  return absl::OkStatus();
}

TEST(ServerSampleTest, TheLearnedPriorSamplesContinuesAndValidatesOverTheWire) {
  server::ServerConfig config;
  config.log_level = "error";
  OwnServer own;
  const absl::Status started = StartOwnServer(config, &own, /*with_sequence_prior=*/true);
  ASSERT_TRUE(started.ok()) << started;
  cl::MotionPriorClient* client = own.client.get();
  absl::StatusOr<cl::ModelInfo> info = client->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->sequence_prior_version, "test-seq-1");
  EXPECT_EQ(info->sequence_prior_step, 20);

  cl::SampleRequest request;
  request.count = 2;
  request.duration_s = 1.5;
  request.seed = 5;
  request.decode_fps = 10;
  absl::StatusOr<cl::SampleResult> a = client->Sample(request);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ(a->prior, cl::SamplePrior::kLearned);
  EXPECT_EQ(a->sequence_prior_version, "test-seq-1");
  ASSERT_EQ(a->latents.size(), 2u);
  ASSERT_EQ(a->decoded.size(), 2u);
  EXPECT_EQ(a->decoded[0].motion.timestamps_s.size(), 16u);
  EXPECT_NE(a->latents[0].z.values, a->latents[1].z.values);
  absl::StatusOr<cl::SampleResult> again = client->Sample(request);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->latents[1].z.values, a->latents[1].z.values) << "same request, same latents";
  for (float v : a->latents[0].z.values) ASSERT_TRUE(std::isfinite(v));
  // Grounded by default (the sequence prior knows its floor): a vertical shift
  // of the whole draw; ground = false leaves it where it decodes, same codes.
  ASSERT_EQ(a->latents[0].origin_m.size(), 3u);
  EXPECT_NE(a->latents[0].origin_m[1], 0.0f);
  request.ground = false;
  absl::StatusOr<cl::SampleResult> ungrounded = client->Sample(request);
  ASSERT_TRUE(ungrounded.ok()) << ungrounded.status();
  EXPECT_EQ(ungrounded->latents[0].origin_m[1], 0.0f);
  EXPECT_EQ(ungrounded->latents[0].z.values, a->latents[0].z.values);
  request.ground = true;

  request.prior = cl::SamplePrior::kGaussian;
  absl::StatusOr<cl::SampleResult> gaussian = client->Sample(request);
  ASSERT_TRUE(gaussian.ok()) << gaussian.status();
  EXPECT_EQ(gaussian->prior, cl::SamplePrior::kGaussian);
  EXPECT_EQ(gaussian->sequence_prior_version, "");

  // Given primitives come back unchanged.
  request.prior = cl::SamplePrior::kDefault;
  cl::FloatArray given;
  given.shape = {2, 16};
  for (int i = 0; i < 32; ++i) given.values.push_back(0.1f * i - 1.0f);
  request.given_z = given;
  absl::StatusOr<cl::SampleResult> kept = client->Sample(request);
  ASSERT_TRUE(kept.ok()) << kept.status();
  EXPECT_EQ(std::vector<float>(kept->latents[0].z.values.begin(), kept->latents[0].z.values.begin() + 32),
            given.values);

  // Continue a motion: its clock and duration plus the extra seconds.
  cl::SampleRequest continuation;
  continuation.count = 1;
  continuation.duration_s = 1.0;
  continuation.decode_fps = 10;
  motion::BodyMotion motion = testing::MakeTestMotion(31, 30.0, 4);
  motion.timestamps = motion.timestamps + 2.0f;
  continuation.continue_from = ToPoseSequence(motion);
  continuation.continue_fit_iterations = 5;
  absl::StatusOr<cl::SampleResult> continued = client->Sample(continuation);
  ASSERT_TRUE(continued.ok()) << continued.status();
  EXPECT_EQ(continued->prior, cl::SamplePrior::kLearned);
  EXPECT_NEAR(continued->latents[0].start_time_s, 2.0, 1e-5);
  EXPECT_NEAR(continued->latents[0].duration_s, 2.0, 1e-5);
  ASSERT_EQ(continued->decoded.size(), 1u);
  EXPECT_NEAR(continued->decoded[0].motion.timestamps_s.front(), 2.0, 1e-5);
  EXPECT_EQ(continued->decoded[0].motion.timestamps_s.size(), 21u);

  // Bad requests name their field.
  auto expect_invalid = [&](const cl::SampleRequest& bad, const std::string& field) {
    const absl::Status s = client->Sample(bad).status();
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << field << ": " << s;
    EXPECT_NE(s.message().find(field), std::string::npos) << s;
  };
  cl::SampleRequest bad = request;
  bad.given_z->shape = {4, 16};
  bad.given_z->values.resize(64, 0.0f);
  expect_invalid(bad, "given_z");
  bad = request;
  bad.given_z->values[3] = std::nanf("");
  expect_invalid(bad, "given_z");
  bad = request;
  bad.betas.assign(9, 0.0f);
  expect_invalid(bad, "betas");
  bad = request;
  bad.betas = {3e38f};
  expect_invalid(bad, "betas");
  bad = request;
  bad.temperature = 1e308;
  expect_invalid(bad, "temperature");
  bad = continuation;
  bad.given_z = given;
  expect_invalid(bad, "continue_from");
  bad = continuation;
  bad.continue_fit_iterations = -1;
  expect_invalid(bad, "continue_fit_iterations");
  bad = continuation;
  bad.prior = cl::SamplePrior::kGaussian;
  expect_invalid(bad, "prior");
}

TEST_F(ServiceTest, WithoutALearnedPriorSampleDrawsFromTheGaussianAndSaysSo) {
  auto client = NewClient();
  cl::SampleRequest request;
  absl::StatusOr<cl::SampleResult> result = client->Sample(request);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->prior, cl::SamplePrior::kGaussian);
  absl::StatusOr<cl::ModelInfo> info = client->GetModelInfo();
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->sequence_prior_version, "");
  request.prior = cl::SamplePrior::kLearned;
  const absl::Status learned = client->Sample(request).status();
  EXPECT_EQ(learned.code(), absl::StatusCode::kFailedPrecondition) << learned;
  EXPECT_NE(learned.message().find("prior"), std::string::npos) << learned;
}

TEST(ServerDeadlineTest, QueuedCallsEndAtTheirDeadline) {
  server::ServerConfig config;
  config.workers = 1;
  config.log_level = "error";
  OwnServer own;
  const absl::Status started = StartOwnServer(config, &own);
  ASSERT_TRUE(started.ok()) << started;
  cl::MotionPriorClient* client = own.client.get();
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(testing::MakeTestMotion(30, 30.0, 9)));
  ASSERT_TRUE(latents.ok());
  std::vector<double> many(3000);
  for (size_t i = 0; i < many.size(); ++i) many[i] = i * 1e-4;
  std::vector<absl::StatusCode> codes(16);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < codes.size(); ++i) {
    threads.emplace_back([&, i] {
      cl::CallOptions call;
      call.timeout_s = 0.02;
      codes[i] = client->Decode(*latents, many, {.joints = true}, call).status().code();
    });
  }
  for (auto& t : threads) t.join();
  int expired = 0;
  for (absl::StatusCode code : codes) {
    EXPECT_TRUE(code == absl::StatusCode::kOk || code == absl::StatusCode::kDeadlineExceeded) << code;
    expired += code == absl::StatusCode::kDeadlineExceeded;
  }
  std::printf("%d of %zu heavy calls ended at their 20 ms deadline\n", expired, codes.size());
  EXPECT_TRUE(client->Decode(*latents, {0.0, 0.5}).ok());
}

TEST(ServerDefaultRefinementTest, AnEncodeThatNamesNoBudgetGetsTheServersDefault) {
  server::ServerConfig config;
  config.log_level = "error";
  config.limits.default_refine_iterations = 7;
  OwnServer own;
  const absl::Status started = StartOwnServer(config, &own);
  ASSERT_TRUE(started.ok()) << started;
  cl::MotionPriorClient* client = own.client.get();
  auto reference =
      model::MotionPriorRuntime::Load({.checkpoint = own.files.checkpoint, .body_model = own.files.body_model});
  ASSERT_TRUE(reference.ok());
  auto info = client->GetModelInfo();
  ASSERT_TRUE(info.ok()) << info.status();
  EXPECT_EQ(info->default_refine_iterations, 7);
  EXPECT_EQ(info->limits.max_refine_iterations, config.limits.max_refine_iterations);
  const motion::BodyMotion m = testing::MakeTestMotion(40, 30.0, 13);
  absl::StatusOr<cl::Latents> latents = client->Encode(ToPoseSequence(m));
  ASSERT_TRUE(latents.ok()) << latents.status();
  auto expected = (*reference)->Encode(m, {.refine_iterations = 7}, nullptr);
  ASSERT_TRUE(expected.ok()) << expected.status();
  EXPECT_LT(MaxAbsDiff(ToTensor(latents->z), expected->z), 1e-4);
  EXPECT_GT(MaxAbsDiff(ToTensor(latents->z), expected->mu), 1e-5) << "the default refinement ran";
  EXPECT_EQ(server::ServerConfig().limits.default_refine_iterations, 25) << "the documented default";
  config.limits.default_refine_iterations = config.limits.max_refine_iterations + 1;
  EXPECT_NE(std::string(config.Validate().message()).find("limits.default_refine_iterations"), std::string::npos);
}

TEST(ServerConfigTest, JsonOverlaysDefaultsAndRejectsUnknownKeys) {
  server::ServerConfig config;
  ASSERT_TRUE(server::ApplyServerConfigJson(
                  R"({"address": "0.0.0.0:6000", "allow_insecure": true, "limits": {"max_frames": 7},
                      "completion": {"default_per_frame_start": false}})",
                  "test",
                  &config)
                  .ok());
  EXPECT_EQ(config.address, "0.0.0.0:6000");
  EXPECT_TRUE(config.allow_insecure);
  EXPECT_TRUE(config.Validate().ok()) << config.Validate();
  EXPECT_EQ(config.limits.max_frames, 7);
  EXPECT_FALSE(config.completion.default_per_frame_start);
  EXPECT_TRUE(server::ServerConfig().completion.default_per_frame_start) << "the documented default";
  EXPECT_EQ(config.checkpoint, "models/prior.ckpt");
  const absl::Status typo = server::ApplyServerConfigJson(R"({"adress": "x"})", "test", &config);
  EXPECT_NE(std::string(typo.message()).find("adress"), std::string::npos) << typo;
  const absl::Status bad = server::ApplyServerConfigJson(R"({"workers": "two"})", "test", &config);
  EXPECT_NE(std::string(bad.message()).find("workers"), std::string::npos) << bad;
  config.limits.max_frames = 0;
  EXPECT_NE(std::string(config.Validate().message()).find("limits.max_frames"), std::string::npos);
}

// Found by fuzz/server_config_fuzzer: a number out of an integer field's range
// was converted with undefined behaviour.
TEST(ServerConfigTest, IntegerKeysTakeWholeNumbersInRangeOnly) {
  server::ServerConfig config;
  const absl::Status huge =
      server::ApplyServerConfigJson(R"({"limits": {"max_timestamps": 4.4e129}})", "test", &config);
  EXPECT_EQ(huge.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(huge.message()).find("max_timestamps"), std::string::npos) << huge;
  const absl::Status wide = server::ApplyServerConfigJson(R"({"workers": 3000000000})", "test", &config);
  EXPECT_NE(std::string(wide.message()).find("workers"), std::string::npos) << wide;
  const absl::Status fraction = server::ApplyServerConfigJson(R"({"workers": 1.5})", "test", &config);
  EXPECT_NE(std::string(fraction.message()).find("whole number"), std::string::npos) << fraction;
  ASSERT_TRUE(server::ApplyServerConfigJson(R"({"workers": 3.0, "limits": {"max_frames": 7}})", "test", &config).ok());
  EXPECT_EQ(config.workers, 3);
  EXPECT_EQ(config.limits.max_frames, 7);
}

TEST(ServerConfigTest, AdvertisedTimestampLimitMustFitTheMessageLimit) {
  server::ServerConfig config;
  EXPECT_TRUE(config.Validate().ok()) << config.Validate();
  config.limits.max_timestamps = 100000;  // Needs ~100 MB with joints: more than 64 MiB.
  const absl::Status status = config.Validate();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(status.message()).find("limits.max_timestamps"), std::string::npos) << status;
  config.limits.max_message_bytes = 128 << 20;
  EXPECT_TRUE(config.Validate().ok()) << config.Validate();
  // Found by fuzz/server_config_fuzzer: the message's byte count overflowed.
  config.limits.max_timestamps = int64_t{444444439999999900};
  EXPECT_NE(std::string(config.Validate().message()).find("limits.max_timestamps"), std::string::npos);
}

TEST(ServerConfigTest, LargeWorkersMustBeWithinTheWorkers) {
  server::ServerConfig config;
  config.workers = 2;
  config.large_workers = 3;
  EXPECT_NE(std::string(config.Validate().message()).find("large_workers"), std::string::npos);
  config.large_workers = 2;
  EXPECT_TRUE(config.Validate().ok()) << config.Validate();
}

}  // namespace
}  // namespace motionprior
