# Torch-free helpers every test links (temporary folders, files, shell, the
# shared data), so tests of torch-free code link no libtorch.
add_library(motionprior_test_support STATIC test_support.cc)
motionprior_target_defaults(motionprior_test_support)
target_link_libraries(motionprior_test_support PUBLIC GTest::gtest)

# Body models for tests: the box model, the shipped open model.
add_library(motionprior_test_body STATIC body_fixtures.cc)
motionprior_target_defaults(motionprior_test_body)
target_link_libraries(motionprior_test_body PUBLIC motionprior_body motionprior_test_support GTest::gtest)
target_compile_definitions(motionprior_test_body PRIVATE MOTIONPRIOR_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# A tiny trained motion prior (and sequence prior) saved as real checkpoints.
add_library(motionprior_test_prior STATIC tiny_prior.cc)
motionprior_target_defaults(motionprior_test_prior)
target_link_libraries(motionprior_test_prior PUBLIC motionprior_model motionprior_test_body)

# A throwaway PostgreSQL server (Debian's initdb and postgres) for the tests
# that need one. FindPostgreSQL needs only libpq-dev (no server headers).
find_package(PostgreSQL REQUIRED)
add_library(motionprior_test_postgres STATIC postgres_server.cc)
motionprior_target_defaults(motionprior_test_postgres)
target_link_libraries(motionprior_test_postgres PUBLIC PostgreSQL::PostgreSQL absl::status absl::statusor
                      PRIVATE absl::strings)

motionprior_add_test(postgres_server_test SOURCES postgres_server_test.cc LIBS motionprior_test_postgres)
