// The bad-input corpus (issue 18): the cases in tests/server/bad_inputs/ —
// wire requests and files for the command-line programs, each with the code
// or exit status it must get — run against a real server over loopback (the
// tiny trained prior) and the real programs. A new hostile input is a new
// block in a case file, not new test code.
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "core/model/prior_runtime.h"
#include "server/server.h"
#include "tests/server/raw_call.h"
#include "tests/server/server_process.h"
#include "tests/server/tiny_prior_server.h"
#include "tests/support/test_support.h"

namespace motionprior {
namespace {

namespace pb = ::google::protobuf;

const std::string kCorpusDir = MOTIONPRIOR_BAD_INPUTS_DIR;

// One block of a case file: its keys and values in order (a key may repeat).
struct Case {
  int line = 0;  // Where the block starts, for messages.
  std::vector<std::pair<std::string, std::string>> fields;

  std::string Get(const std::string& key) const {
    for (const auto& [k, v] : fields) {
      if (k == key) return v;
    }
    return "";
  }
  std::string Where() const { return absl::StrCat("line ", line, ": ", Get("case")); }
};

// The case file's format is described at the top of each file.
std::vector<Case> ReadCases(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << "cannot read " << path;
  std::vector<Case> cases;
  Case current;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (!line.empty() && line[0] == '#') continue;
    if (absl::StripAsciiWhitespace(line).empty()) {
      if (!current.fields.empty()) cases.push_back(std::move(current));
      current = Case();
      continue;
    }
    if (line[0] == ' ' || line[0] == '\t') {
      EXPECT_FALSE(current.fields.empty()) << path << ":" << number << ": a continuation line without a key";
      if (!current.fields.empty()) absl::StrAppend(&current.fields.back().second, " ", absl::StripAsciiWhitespace(line));
      continue;
    }
    const size_t colon = line.find(':');
    EXPECT_NE(colon, std::string::npos) << path << ":" << number << ": expected \"key: value\"";
    if (colon == std::string::npos) continue;
    if (current.fields.empty()) current.line = number;
    current.fields.emplace_back(line.substr(0, colon), std::string(absl::StripAsciiWhitespace(line.substr(colon + 1))));
  }
  if (!current.fields.empty()) cases.push_back(std::move(current));
  return cases;
}

// "${N x TEXT}" -> N copies of TEXT joined by ", ".
std::string ExpandRepeats(std::string text) {
  for (size_t at = text.find("${"); at != std::string::npos; at = text.find("${", at)) {
    const size_t end = text.find('}', at);
    const size_t x = text.find(" x ", at);
    int count = 0;
    if (end == std::string::npos || x == std::string::npos || x > end ||
        !absl::SimpleAtoi(text.substr(at + 2, x - at - 2), &count)) {
      ADD_FAILURE() << "bad ${N x TEXT} in: " << text.substr(at, 40);
      return text;
    }
    std::vector<std::string> copies(count, text.substr(x + 3, end - x - 3));
    const std::string expanded = absl::StrJoin(copies, ", ");
    text.replace(at, end + 1 - at, expanded);
    at += expanded.size();
  }
  return text;
}

std::string FromHex(const std::string& hex) {
  std::string bytes;
  for (size_t i = 0; i + 1 < hex.size(); i += 2) {
    bytes.push_back(static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  }
  return bytes;
}

// Every float and double in `message`, at any depth, is finite.
bool AllFinite(const pb::Message& message, std::string* where) {
  const pb::Reflection* reflection = message.GetReflection();
  std::vector<const pb::FieldDescriptor*> fields;
  reflection->ListFields(message, &fields);
  for (const pb::FieldDescriptor* field : fields) {
    const int n = field->is_repeated() ? reflection->FieldSize(message, field) : 1;
    for (int i = 0; i < n; ++i) {
      double value = 0;
      switch (field->cpp_type()) {
        case pb::FieldDescriptor::CPPTYPE_FLOAT:
          value = field->is_repeated() ? reflection->GetRepeatedFloat(message, field, i)
                                       : reflection->GetFloat(message, field);
          break;
        case pb::FieldDescriptor::CPPTYPE_DOUBLE:
          value = field->is_repeated() ? reflection->GetRepeatedDouble(message, field, i)
                                       : reflection->GetDouble(message, field);
          break;
        case pb::FieldDescriptor::CPPTYPE_MESSAGE:
          if (!AllFinite(field->is_repeated() ? reflection->GetRepeatedMessage(message, field, i)
                                              : reflection->GetMessage(message, field),
                         where)) {
            *where = absl::StrCat(field->name(), "[", i, "].", *where);
            return false;
          }
          continue;
        default:
          continue;
      }
      if (!std::isfinite(value)) {
        *where = absl::StrCat(field->name(), "[", i, "] = ", value);
        return false;
      }
    }
  }
  return true;
}

class BadInputCorpusTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    testing::TinyPriorServerOptions options;
    options.config.log_level = "off";
    options.config.workers = 2;
    options.config.torch_threads = 1;
    options.job_store_file = "jobs.sqlite";
    options.config.completion.init_encoder = "";
    auto server = testing::TinyPriorServer::Start(options);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = server->release();
  }
  static void TearDownTestSuite() {
    delete server_;
  }

  // The file {generated:name} stands for, written on first use.
  static std::string Generated(const std::string& name) {
    if (name == "deep_json") {
      const std::string path = server_->dir().File("deep.json");
      std::ofstream(path) << std::string(200000, '[') << std::string(200000, ']');
      return path;
    }
    if (name == "deep_bvh") {
      const std::string path = server_->dir().File("deep.bvh");
      std::ofstream out(path);
      out << "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
             "Yrotation\n";
      for (int j = 1; j < 100000; ++j) out << "JOINT j" << j << "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
      out << std::string(100000, '}') << "\nMOTION\nFrames: 1\nFrame Time: 0.033\n0\n";
      return path;
    }
    ADD_FAILURE() << "no generator " << name;
    return "";
  }

  static std::string Expand(const std::string& text) {
    std::string out = absl::StrReplaceAll(text, {{"{files}", kCorpusDir + "/files"},
                                                 {"{out}", server_->dir().path()},
                                                 {"{models}", MOTIONPRIOR_MODELS_DIR},
                                                 {"{target}", server_->target()}});
    for (size_t at = out.find("{generated:"); at != std::string::npos; at = out.find("{generated:")) {
      const size_t end = out.find('}', at);
      out.replace(at, end + 1 - at, Generated(out.substr(at + 11, end - at - 11)));
    }
    return out;
  }

  static testing::TinyPriorServer* server_;
};

testing::TinyPriorServer* BadInputCorpusTest::server_ = nullptr;

TEST_F(BadInputCorpusTest, EveryWireRequestGetsItsCode) {
  const std::vector<Case> cases = ReadCases(kCorpusDir + "/rpc_cases.txt");
  ASSERT_GE(cases.size(), 30u);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.Where());
    const std::string call = c.Get("call");
    const std::vector<std::string> path = absl::StrSplit(absl::StripPrefix(call, "/"), '/');
    ASSERT_EQ(path.size(), 2u) << "call: " << call;
    const pb::ServiceDescriptor* service = pb::DescriptorPool::generated_pool()->FindServiceByName(path[0]);
    ASSERT_NE(service, nullptr) << "no service " << path[0];
    const pb::MethodDescriptor* method = service->FindMethodByName(path[1]);
    ASSERT_NE(method, nullptr) << "no method " << call;
    std::vector<std::string> messages;
    for (const auto& [key, value] : c.fields) {
      if (key == "bytes") messages.push_back(FromHex(value));
      if (key != "request") continue;
      std::unique_ptr<pb::Message> request(
          pb::MessageFactory::generated_factory()->GetPrototype(method->input_type())->New());
      ASSERT_TRUE(pb::TextFormat::ParseFromString(ExpandRepeats(value), request.get())) << "request: " << value;
      messages.push_back(request->SerializeAsString());
    }
    ASSERT_FALSE(messages.empty()) << "a case needs a request or bytes";

    std::vector<std::string> responses;
    const grpc::Status status = testing::RawCall(server_->port(), call, messages, &responses, 60);
    const std::string expect = c.Get("expect");
    const std::string code = expect.substr(0, expect.find(' '));
    const std::string text = expect.size() > code.size() ? expect.substr(code.size() + 1) : "";
    EXPECT_EQ(absl::StatusCodeToString(static_cast<absl::StatusCode>(status.error_code())), code)
        << status.error_message();
    EXPECT_NE(status.error_message().find(text), std::string::npos)
        << "\"" << status.error_message() << "\" does not contain \"" << text << "\"";
    if (status.ok()) {
      ASSERT_FALSE(responses.empty());
      for (const std::string& bytes : responses) {
        std::unique_ptr<pb::Message> response(
            pb::MessageFactory::generated_factory()->GetPrototype(method->output_type())->New());
        ASSERT_TRUE(response->ParseFromString(bytes));
        std::string where;
        EXPECT_TRUE(AllFinite(*response, &where)) << "an OK answer holds " << where;
      }
    }
  }
}

TEST_F(BadInputCorpusTest, EveryCommandLineGetsItsExitStatus) {
  const std::vector<Case> cases = ReadCases(kCorpusDir + "/cli_cases.txt");
  ASSERT_GE(cases.size(), 15u);
  for (const Case& c : cases) {
    SCOPED_TRACE(c.Where());
    std::vector<std::string> args = absl::StrSplit(Expand(c.Get("run")), ' ', absl::SkipEmpty());
    ASSERT_FALSE(args.empty());
    for (std::string& arg : args) arg = absl::StrReplaceAll(arg, {{"\\n", "\n"}});
    const std::string program = args.front();
    args.erase(args.begin());
    std::string binary;
    if (program == "motionprior") binary = MOTIONPRIOR_CLI_BINARY;
    if (program == "motionprior-encode-file") binary = MOTIONPRIOR_ENCODE_FILE_BINARY;
    ASSERT_FALSE(binary.empty()) << "unknown program " << program;
    const std::string log = server_->dir().File("cli.log");
    const int exit_code = testing::WaitExit(testing::StartProcess(binary, args, log), 120);
    const std::string output = testing::ReadAll(log);
    const std::string expect = c.Get("expect");
    const std::string status = expect.substr(0, expect.find(' '));
    const std::string text = expect.size() > status.size() ? expect.substr(status.size() + 1) : "";
    EXPECT_EQ(std::to_string(exit_code), status) << output;
    EXPECT_NE(output.find(text), std::string::npos) << "the output does not contain \"" << text << "\":\n" << output;
  }
}

}  // namespace
}  // namespace motionprior
