// File: test_support.h
//
// Helpers shared by motionprior's tests:
// - SharedDataDir(): ../shared/data (or $MOTIONPRIOR_SHARED_DIR/data) when it
//   exists; tests that need real data skip with MP_SKIP_WITHOUT_SHARED_DATA().
// - TempDir: a fresh folder removed at scope exit.
// - ReadAll(), RunShell(), RunShellLogged(): a file's text; a shell command's exit code (the
//   tool and CLI tests run the programs as a user does).
// Torch-free (every test links it); the body-model fixtures are in
// body_fixtures.h, the tiny trained prior in tiny_prior.h.
#ifndef MOTIONPRIOR_TESTS_SUPPORT_TEST_SUPPORT_H_
#define MOTIONPRIOR_TESTS_SUPPORT_TEST_SUPPORT_H_

#include <gtest/gtest.h>

#include <optional>
#include <string>

namespace motionprior::testing {

// The shared data folder (containing mocap/ and body/), if present.
std::optional<std::string> SharedDataDir();

#define MP_SKIP_WITHOUT_SHARED_DATA(dir_var)                                                        \
  const std::optional<std::string> dir_var##_opt = ::motionprior::testing::SharedDataDir();         \
  if (!dir_var##_opt) GTEST_SKIP() << "../shared/data is missing (set MOTIONPRIOR_SHARED_DIR); "   \
                                      "skipping a test that needs the real data";                  \
  const std::string dir_var = *dir_var##_opt

// The whole text of `path` ("" when it cannot be read).
std::string ReadAll(const std::string& path);
// Runs `command` with /bin/sh; its exit code, -1 when it did not exit normally.
int RunShell(const std::string& command);
// The same with stdout and stderr together in the file `log`, whose text goes
// to *output when given (what the program said, for the failure message).
int RunShellLogged(const std::string& command, const std::string& log, std::string* output = nullptr);

class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SUPPORT_TEST_SUPPORT_H_
