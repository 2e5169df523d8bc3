// File: raw_call.h
//
// gRPC calls with hand-made message bytes, for what the generated stubs
// cannot send: bytes that do not parse, a stream truncated by such a message,
// requests written as text in a data file (bad_inputs/). The wire format does
// not tell unary from streaming calls, so one call shape serves every method:
// write each message, close the stream, read every response.
#ifndef MOTIONPRIOR_TESTS_SERVER_RAW_CALL_H_
#define MOTIONPRIOR_TESTS_SERVER_RAW_CALL_H_

#include <grpcpp/support/status.h>

#include <string>
#include <vector>

namespace motionprior::testing {

// Calls `method` ("/package.Service/Method") on 127.0.0.1:`port` with
// `messages` (serialized bytes, any); the responses' bytes go to *responses
// when given. Returns the call's status.
grpc::Status RawCall(int port, const std::string& method, const std::vector<std::string>& messages,
                     std::vector<std::string>* responses = nullptr, double timeout_s = 10);

}  // namespace motionprior::testing

#endif  // MOTIONPRIOR_TESTS_SERVER_RAW_CALL_H_
