// Segment repair's pieces (core/completion/segment_repair.h): the worst
// window of a fit, the splice of a patch into a motion, the dense timestamps,
// and their refusals of bad input.
#include "core/completion/segment_repair.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

namespace motionprior::completion {
namespace {

TEST(WorstWindowTest, FindsTheStretchWithTheHighestMeanError) {
  // 5 fps: a 1 s window holds 6 frames; frames 10-13 are bad.
  std::vector<double> t;
  for (int f = 0; f < 20; ++f) t.push_back(0.2 * f);
  at::Tensor error = torch::full({20}, 10.0, torch::kDouble);
  error.narrow(0, 10, 4).fill_(50.0);
  auto worst = WorstWindow(t, error, 0.6);  // 4 frames
  ASSERT_TRUE(worst.ok()) << worst.status();
  EXPECT_NEAR(worst->begin, 2.0, 1e-12);
  EXPECT_NEAR(worst->end, 2.6, 1e-12);
  // A longer window keeps the bad frames; ties go to the earliest.
  worst = WorstWindow(t, error, 1.0);
  ASSERT_TRUE(worst.ok());
  EXPECT_LE(worst->begin, 2.0 + 1e-12);
  EXPECT_GE(worst->end, 2.6 - 1e-12);
  EXPECT_NEAR(worst->end - worst->begin, 1.0, 1e-9);
  EXPECT_NEAR(worst->begin, 1.6, 1e-12);
  // Shorter than a frame interval: the single worst frame.
  error[15] = 90.0;
  worst = WorstWindow(t, error, 0.05);
  ASSERT_TRUE(worst.ok());
  EXPECT_DOUBLE_EQ(worst->begin, t[15]);
  EXPECT_DOUBLE_EQ(worst->end, t[15]);
  // The last frames alone are not a window: a 1 s window ends there whole.
  error.fill_(10.0);
  error[19] = 90.0;
  worst = WorstWindow(t, error, 1.0);
  ASSERT_TRUE(worst.ok());
  EXPECT_NEAR(worst->begin, 2.8, 1e-12);
  EXPECT_NEAR(worst->end, 3.8, 1e-12);
  // Longer than the sequence: all of it.
  worst = WorstWindow(t, error, 10.0);
  ASSERT_TRUE(worst.ok());
  EXPECT_DOUBLE_EQ(worst->begin, 0.0);
  EXPECT_DOUBLE_EQ(worst->end, t.back());
}

TEST(WorstWindowTest, RefusesBadInputNamingIt) {
  const std::vector<double> t = {0.0, 0.1, 0.2};
  EXPECT_NE(WorstWindow(t, torch::zeros({2}), 1.0).status().message().find("one per timestamp"), std::string::npos);
  EXPECT_NE(WorstWindow(t, torch::tensor({1.0, std::nan(""), 2.0}), 1.0).status().message().find("non-finite"),
            std::string::npos);
  EXPECT_NE(WorstWindow({0.0, 0.2, 0.1}, torch::zeros({3}), 1.0).status().message().find("increasing"),
            std::string::npos);
  EXPECT_NE(WorstWindow(t, torch::zeros({3}), 0.0).status().message().find("window_seconds"), std::string::npos);
  EXPECT_FALSE(WorstWindow({}, torch::zeros({0}), 1.0).ok());
}

motion::BodyMotion Motion(const at::Tensor& timestamps, float value) {
  const int64_t n = timestamps.size(0);
  return {torch::zeros({8}), torch::full({n, 20, 6}, value), torch::full({n, 3}, value), timestamps, 30.0, "m"};
}

TEST(SpliceFramesTest, ReplacesExactlyTheFramesInsideTheSpan) {
  const at::Tensor t = DenseTimestamps(0.0, 1.0, 10.0);  // 0, 0.1, ..., 1.0
  ASSERT_EQ(t.size(0), 11);
  const TimeSpan span{0.3, 0.6};
  const at::Tensor inside = IndicesInside(t, span);
  EXPECT_TRUE(torch::equal(inside, torch::tensor({3, 4, 5, 6}, torch::kLong)));
  const motion::BodyMotion base = Motion(t, 1.0f), patch = Motion(t.index_select(0, inside), 2.0f);
  auto spliced = SpliceFrames(base, patch, 3);
  ASSERT_TRUE(spliced.ok()) << spliced.status();
  for (int64_t f = 0; f < 11; ++f) {
    const float want = (f >= 3 && f <= 6) ? 2.0f : 1.0f;
    EXPECT_EQ(spliced->rotations[f].max().item<float>(), want) << f;
    EXPECT_EQ(spliced->translation[f].min().item<float>(), want) << f;
  }
  EXPECT_TRUE(torch::equal(spliced->timestamps, base.timestamps));
  EXPECT_EQ(base.rotations.max().item<float>(), 1.0f) << "the base is not changed";

  // A patch past the base's end, or at other times, is refused.
  EXPECT_NE(SpliceFrames(base, patch, 8).status().message().find("inside"), std::string::npos);
  EXPECT_NE(SpliceFrames(base, Motion(t.index_select(0, inside) + 0.05, 2.0f), 3).status().message().find(
                "timestamps"),
            std::string::npos);
}

TEST(DenseTimestampsTest, IncludesBothEnds) {
  const at::Tensor t = DenseTimestamps(1.0, 1.25, 10.0);  // 1.0, 1.1, 1.2, 1.25
  ASSERT_EQ(t.size(0), 4);
  EXPECT_DOUBLE_EQ(t[0].item<double>(), 1.0);
  EXPECT_NEAR(t[2].item<double>(), 1.2, 1e-12);
  EXPECT_DOUBLE_EQ(t[3].item<double>(), 1.25);
  EXPECT_EQ(DenseTimestamps(2.0, 2.0, 30.0).size(0), 1);
}

}  // namespace
}  // namespace motionprior::completion
