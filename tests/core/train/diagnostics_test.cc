// The encoder / refined / bound diagnostic on a tiny trained model: more
// refinement never reconstructs worse, and the rows are well formed.
#include "core/train/diagnostics.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/model/losses.h"
#include "tests/core/model/synthetic_motion.h"
#include "tests/core/model/tiny_options.h"
#include "tests/support/body_fixtures.h"
#include "tests/support/test_support.h"

namespace motionprior::train {
namespace {

TEST(DiagnosticsTest, RefinementAndTheBoundNeverReconstructWorseThanTheEncoder) {
  torch::manual_seed(5);
  auto body = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  ASSERT_TRUE(body.ok());
  std::vector<motion::BodyMotion> clips;
  for (int i = 0; i < 3; ++i) clips.push_back(testing::SyntheticMotion(100, 20.0, 50 + i));
  WindowOptions window_options;
  window_options.frames = 30;
  window_options.min_seconds = 2.0;
  window_options.max_seconds = 3.0;
  auto windows = FixedWindows(clips, *body, window_options, 6, /*seed=*/9);
  ASSERT_TRUE(windows.ok()) << windows.status();
  auto again = FixedWindows(clips, *body, window_options, 6, /*seed=*/9);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE(torch::equal((*windows)[5].timestamps, (*again)[5].timestamps)) << "fixed windows must be fixed";

  model::MotionPrior prior(testing::TinyModelOptions());
  DiagnosticOptions options;
  options.refine_iterations = {5, 30};
  options.bound_max_iterations = 200;
  options.batch_size = 4;  // Two batches, one of them short.
  auto result = DiagnoseReconstruction(*prior, *body, *windows, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->stages.size(), 4u);
  EXPECT_EQ(result->windows, 6);
  EXPECT_EQ(result->stages[0].label, "encoder");
  EXPECT_EQ(result->stages[0].mean_iterations, 0);
  EXPECT_EQ(result->stages[1].mean_iterations, 5);
  EXPECT_EQ(result->stages[3].label, "bound");
  EXPECT_GT(result->stages[3].mean_iterations, 5);
  // The untrained encoder is far off; refinement through the decoder helps.
  EXPECT_LT(result->stages[2].mpjpe_mm, result->stages[0].mpjpe_mm);
  EXPECT_LE(result->stages[3].mpjpe_mm, result->stages[2].mpjpe_mm * 1.05);
  for (const StageResult& s : result->stages) {
    EXPECT_EQ(s.per_joint_mm.size(), 22u);
    EXPECT_GT(s.root_orientation_deg, 0);
    EXPECT_GE(s.mpjpe_mm, 0);
  }
  const std::string rows = result->MarkdownRows("tiny");
  EXPECT_NE(rows.find("| tiny (6 windows) | bound |"), std::string::npos) << rows;

  options.refine_iterations = {0};
  EXPECT_FALSE(DiagnoseReconstruction(*prior, *body, *windows, options).ok());
}

}  // namespace
}  // namespace motionprior::train
