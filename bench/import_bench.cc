// import_bench: import + retarget throughput over a whole mocap manifest
// (default: the shared corpus), in source frames per second, per rig and in
// total, split into reading (parse + gunzip) and retargeting.
//
//   build/release/bench/import_bench [--manifest M] [--model models/open_body.npz] [--repeat 1]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "core/body/body_model.h"
#include "core/motion/clip_importer.h"
#include "core/motion/manifest.h"

namespace mm = motionprior::motion;

int main(int argc, char** argv) {
  std::string manifest = "../shared/data/mocap/manifest.csv", model_path = "models/open_body.npz";
  int repeat = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--manifest") manifest = argv[i + 1];
    else if (flag == "--model") model_path = argv[i + 1];
    else if (flag == "--repeat") repeat = std::max(1, std::atoi(argv[i + 1]));
  }
  auto rows = mm::ReadManifest(manifest);
  if (!rows.ok()) {
    std::fprintf(stderr, "%s\n", std::string(rows.status().message()).c_str());
    return 1;
  }
  auto model = motionprior::body::BodyModel::Load(model_path);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", std::string(model.status().message()).c_str());
    return 1;
  }
  auto target = mm::RetargetTarget::FromBodyModel(*model);
  auto maps = mm::JointMapLibrary::Load(mm::DefaultJointMapDir());
  if (!target.ok() || !maps.ok()) {
    std::fprintf(stderr, "target or joint maps failed\n");
    return 1;
  }
  const std::string dir = std::filesystem::path(manifest).parent_path().string();
  struct Totals {
    int64_t clips = 0, frames = 0;
    double read_s = 0, retarget_s = 0;
  };
  std::map<std::string, Totals> by_rig;
  Totals all;
  using Clock = std::chrono::steady_clock;
  for (int r = 0; r < repeat; ++r) {
    mm::ClipImporter importer(&*maps, &*target);
    for (const mm::ManifestRow& row : *rows) {
      mm::ClipRequest request{dir + "/" + row.path, mm::MotionFormat::kAuto, row.rig, row.fps, ""};
      const auto t0 = Clock::now();
      auto skeleton = importer.ReadSkeleton(request);
      const auto t1 = Clock::now();
      if (!skeleton.ok()) continue;
      auto map = maps->Find(row.rig);
      if (!map.ok()) continue;
      mm::RetargetOptions options;
      options.fps = row.fps;
      auto motion = mm::Retarget(*skeleton, **map, *target, options);
      const auto t2 = Clock::now();
      if (!motion.ok()) continue;
      for (Totals* t : {&by_rig[row.rig], &all}) {
        t->clips += 1;
        t->frames += skeleton->num_frames;
        t->read_s += std::chrono::duration<double>(t1 - t0).count();
        t->retarget_s += std::chrono::duration<double>(t2 - t1).count();
      }
    }
  }
  std::printf("%-16s %6s %9s %10s %12s %12s %12s\n", "rig", "clips", "frames", "seconds", "read fr/s", "retarget fr/s",
              "total fr/s");
  auto print = [](const std::string& name, const Totals& t) {
    const double total = t.read_s + t.retarget_s;
    std::printf("%-16s %6lld %9lld %10.2f %12.0f %12.0f %12.0f\n", name.c_str(), static_cast<long long>(t.clips),
                static_cast<long long>(t.frames), total, t.frames / t.read_s, t.frames / t.retarget_s,
                t.frames / total);
  };
  for (const auto& [rig, t] : by_rig) print(rig, t);
  print("all", all);
  return 0;
}
