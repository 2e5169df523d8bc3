# Offline programs: each parses flags, calls core, prints. MOTIONPRIOR_TRAINING_ONLY leaves out those that
# need spdlog or the client layer.

# What every program shares (support/program.h: exit codes, Fail, the flag parse, the progress line); torch-free,
# so the client's CLI and the server's main link it too.
add_library(motionprior_program STATIC support/program.cc)
motionprior_target_defaults(motionprior_program)
target_link_libraries(motionprior_program PUBLIC absl::status PRIVATE CLI11::CLI11 absl::strings absl::str_format)

# The body model and corpus the training and evaluation tools load (support/corpus_inputs.h).
add_library(motionprior_corpus_inputs STATIC support/corpus_inputs.cc)
motionprior_target_defaults(motionprior_corpus_inputs)
target_link_libraries(motionprior_corpus_inputs PUBLIC motionprior_motion motionprior_body absl::status absl::statusor
                      PRIVATE absl::strings)

if(NOT MOTIONPRIOR_TRAINING_ONLY)
# BodyMotion and tensors as the client library's types (support/client_motion.h), for what calls the service
# holding core motions: motionprior-encode-file and the service tests.
add_library(motionprior_client_motion STATIC support/client_motion.cc)
motionprior_target_defaults(motionprior_client_motion)
target_link_libraries(motionprior_client_motion PUBLIC motionprior_client motionprior_motion)

add_executable(motionprior-body body_tool.cc)
motionprior_target_defaults(motionprior-body)
target_link_libraries(motionprior-body PRIVATE motionprior_program motionprior_body CLI11::CLI11
                      nlohmann_json::nlohmann_json spdlog::spdlog)
endif()


add_executable(motionprior-build-body-model build_body_model.cc)
motionprior_target_defaults(motionprior-build-body-model)
target_link_libraries(motionprior-build-body-model PRIVATE motionprior_program motionprior_makehuman CLI11::CLI11)

add_executable(motionprior-render-body render_body.cc)
motionprior_target_defaults(motionprior-render-body)
target_link_libraries(motionprior-render-body PRIVATE motionprior_program motionprior_makehuman motionprior_render
                      CLI11::CLI11)

# Film strips of motions (support/film_strip.h), for the tools that draw bodies.
add_library(motionprior_film_strip STATIC support/film_strip.cc)
motionprior_target_defaults(motionprior_film_strip)
target_link_libraries(motionprior_film_strip PUBLIC motionprior_motion motionprior_body motionprior_render)

# Motion import and the training corpus (issue 4).
add_executable(motionprior-import import_motion.cc)
motionprior_target_defaults(motionprior-import)
target_link_libraries(motionprior-import PRIVATE motionprior_program motionprior_motion motionprior_io
                      motionprior_corpus_inputs motionprior_film_strip CLI11::CLI11)

add_executable(motionprior-render render_motion.cc)
motionprior_target_defaults(motionprior-render)
target_link_libraries(motionprior-render PRIVATE motionprior_program motionprior_motion motionprior_corpus_inputs
                      motionprior_film_strip CLI11::CLI11)

add_executable(motionprior-build-corpus build_corpus.cc)
motionprior_target_defaults(motionprior-build-corpus)
target_link_libraries(motionprior-build-corpus PRIVATE motionprior_program motionprior_motion CLI11::CLI11
                      absl::strings)

add_executable(motionprior-train train.cc)
motionprior_target_defaults(motionprior-train)
target_link_libraries(motionprior-train PRIVATE motionprior_program motionprior_corpus_inputs motionprior_train
                      CLI11::CLI11)

# A checkpoint without its optimizer state, for shipping (models/prior.ckpt).
add_executable(motionprior-export-weights export_weights.cc)
motionprior_target_defaults(motionprior-export-weights)
target_link_libraries(motionprior-export-weights PRIVATE motionprior_program motionprior_model CLI11::CLI11)

add_executable(motionprior-evaluate evaluate.cc)
motionprior_target_defaults(motionprior-evaluate)
target_link_libraries(motionprior-evaluate PRIVATE motionprior_program motionprior_corpus_inputs motionprior_train
                      motionprior_render CLI11::CLI11)

if(NOT MOTIONPRIOR_TRAINING_ONLY)
# Capture file / corpus clip -> latents through a running server (issue 6; links core for the importers).
add_executable(motionprior-encode-file encode_file.cc)
motionprior_target_defaults(motionprior-encode-file)
target_link_libraries(motionprior-encode-file PRIVATE motionprior_program motionprior_motion motionprior_corpus_inputs motionprior_client_motion
                      motionprior_cli_files
                      CLI11::CLI11)
endif()

add_executable(motionprior-corpus-stats corpus_stats.cc)
motionprior_target_defaults(motionprior-corpus-stats)
target_link_libraries(motionprior-corpus-stats PRIVATE motionprior_program motionprior_motion CLI11::CLI11)

add_executable(motionprior-train-init-encoder train_init_encoder.cc)
motionprior_target_defaults(motionprior-train-init-encoder)
target_link_libraries(motionprior-train-init-encoder PRIVATE motionprior_program motionprior_corpus_inputs
                      motionprior_completion_offline CLI11::CLI11)

# Completion from sparse point clouds (issue 7): the Table 1 evaluation.
add_executable(motionprior-evaluate-completion evaluate_completion.cc)
motionprior_target_defaults(motionprior-evaluate-completion)
target_link_libraries(motionprior-evaluate-completion PRIVATE motionprior_program motionprior_corpus_inputs
                      motionprior_completion_offline CLI11::CLI11)

if(NOT MOTIONPRIOR_TRAINING_ONLY)
# Completion on the user's own point clouds (issue 7); reads them with the CLI's torch-free reader.
add_executable(motionprior-sample-clouds sample_clouds.cc)
motionprior_target_defaults(motionprior-sample-clouds)
target_link_libraries(motionprior-sample-clouds PRIVATE motionprior_program motionprior_completion_offline
                      motionprior_io CLI11::CLI11)
endif()

if(NOT MOTIONPRIOR_TRAINING_ONLY)
add_executable(motionprior-complete complete.cc)
motionprior_target_defaults(motionprior-complete)
target_link_libraries(motionprior-complete PRIVATE motionprior_program motionprior_completion motionprior_io
                      CLI11::CLI11)
endif()

add_executable(motionprior-train-sequence-prior train_sequence_prior.cc)
motionprior_target_defaults(motionprior-train-sequence-prior)
target_link_libraries(motionprior-train-sequence-prior PRIVATE motionprior_program motionprior_corpus_inputs
                      motionprior_train CLI11::CLI11)

# Realism of sampled motions (issue 14): real windows, reconstructions, N(0, I) and learned-prior samples.
add_executable(motionprior-evaluate-sampling evaluate_sampling.cc)
motionprior_target_defaults(motionprior-evaluate-sampling)
target_link_libraries(motionprior-evaluate-sampling PRIVATE motionprior_program motionprior_train motionprior_render
                      CLI11::CLI11)
