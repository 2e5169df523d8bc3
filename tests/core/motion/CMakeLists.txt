motionprior_add_test(motion_test
  SOURCES bvh_import_test.cc asf_amc_import_test.cc bvh_export_test.cc retarget_test.cc augment_resample_test.cc
          corpus_test.cc synthetic_rig.cc synthetic_rig_test.cc
          joint_map_suggestion_test.cc gltf_export_test.cc retarget_quality_test.cc
  LIBS motionprior_motion motionprior_test_body ZLIB::ZLIB nlohmann_json::nlohmann_json)
motionprior_add_test(motion_real_data_test SOURCES real_data_test.cc LIBS motionprior_motion motionprior_test_body)
# A rig nobody here has, through --suggest-map's map, against the shipped prior.
motionprior_add_test(foreign_rig_test SOURCES foreign_rig_test.cc synthetic_rig.cc
  LIBS motionprior_motion motionprior_model motionprior_test_body)
target_compile_definitions(foreign_rig_test PRIVATE MOTIONPRIOR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
