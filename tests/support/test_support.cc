#include "tests/support/test_support.h"

#include <stdlib.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace motionprior::testing {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

int RunShell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int RunShellLogged(const std::string& command, const std::string& log, std::string* output) {
  const int code = RunShell(command + " > " + log + " 2>&1");
  if (output != nullptr) *output = ReadAll(log);
  return code;
}

std::optional<std::string> SharedDataDir() {
  std::string base;
  if (const char* env = std::getenv("MOTIONPRIOR_SHARED_DIR"); env != nullptr && *env != '\0') base = env;
  else base = "../shared";
  const std::filesystem::path data = std::filesystem::path(base) / "data";
  if (std::filesystem::is_directory(data / "mocap") || std::filesystem::is_directory(data / "body")) {
    return data.string();
  }
  return std::nullopt;
}

TempDir::TempDir() {
  std::string pattern = (std::filesystem::temp_directory_path() / "motionprior_test_XXXXXX").string();
  char* made = mkdtemp(pattern.data());
  path_ = made != nullptr ? std::string(made) : std::string();
}

TempDir::~TempDir() {
  std::error_code ignored;
  if (!path_.empty()) std::filesystem::remove_all(path_, ignored);
}

}  // namespace motionprior::testing
