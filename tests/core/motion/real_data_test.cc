// Tests on the real shared mocap files (../shared/data/mocap); they skip with
// a message when the folder is missing.
#include <gtest/gtest.h>

#include <cstdio>

#include "core/body/body_model.h"
#include "core/motion/joint_map.h"
#include "core/motion/motion_import.h"
#include "core/motion/retarget.h"
#include "tests/support/test_support.h"

namespace motionprior::motion {
namespace {

RetargetTarget BoxTarget() {
  auto model = body::BodyModel::Create(testing::MakeBoxBodyModelData(), "box");
  EXPECT_TRUE(model.ok()) << model.status();
  auto target = RetargetTarget::FromBodyModel(*model);
  EXPECT_TRUE(target.ok()) << target.status();
  return *target;
}

struct Case {
  const char* file;
  const char* rig;
};

TEST(RealDataTest, EveryRigRetargetsWithinGoals) {
  MP_SKIP_WITHOUT_SHARED_DATA(shared);
  auto library = JointMapLibrary::Load(DefaultJointMapDir());
  ASSERT_TRUE(library.ok()) << library.status();
  const RetargetTarget target = BoxTarget();
  SkeletonMotionReader reader;
  for (const Case& c : {Case{"cmu_mb/02_01.bvh.gz", "cmu_mb"}, Case{"cmu_daz/60_01.bvh.gz", "cmu_daz"},
                        Case{"cmu_daz2/02_02.bvh.gz", "cmu_daz2"}, Case{"cmu_iclone_cc/01_08.bvh.gz", "cmu_iclone_cc"},
                        Case{"cmu_iclone_cc/02_01.bvh.gz", "cmu_iclone_cc"},
                        Case{"hdm05/amc/HDM_bd_squat1Reps_002_120.amc.gz", "hdm05"}}) {
    SCOPED_TRACE(c.file);
    auto skeleton = reader.Read(shared + "/mocap/" + c.file);
    ASSERT_TRUE(skeleton.ok()) << skeleton.status();
    auto map = library->Find(c.rig);
    ASSERT_TRUE(map.ok()) << map.status();
    RetargetSummary summary;
    auto motion = Retarget(*skeleton, **map, target, RetargetOptions{}, &summary);
    ASSERT_TRUE(motion.ok()) << motion.status();
    std::printf("%s\n", summary.BriefReport().c_str());
    for (const BoneError& b : summary.bones) {
      std::printf("   %-28s %s mean %6.2f max %6.2f\n", b.name.c_str(), b.structural ? "S" : " ", b.mean(),
                  b.max_degrees);
    }
    EXPECT_LT(summary.MeanDegrees(), 3.0);
    EXPECT_LT(summary.MaxDegrees(), 15.0);
  }
}

}  // namespace
}  // namespace motionprior::motion
