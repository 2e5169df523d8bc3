#include "server/reflection_service.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <algorithm>
#include <set>

#include "absl/strings/str_cat.h"
#include "grpc/health/v1/health.pb.h"
#include "grpc/reflection/v1/reflection.grpc.pb.h"
#include "grpc/reflection/v1alpha/reflection.grpc.pb.h"
#include "server/grpc_status.h"
#include "server/safe_text.h"

namespace motionprior::server {

namespace pb = ::google::protobuf;

// The files reflection may show: those of the offered services and,
// transitively, what they import.
struct ReflectionService::Index {
  const pb::DescriptorPool* pool = pb::DescriptorPool::generated_pool();
  std::vector<std::string> services;  // Sorted.
  std::set<const pb::FileDescriptor*> files;

  void AddFile(const pb::FileDescriptor* file) {
    if (!files.insert(file).second) return;
    for (int i = 0; i < file->dependency_count(); ++i) AddFile(file->dependency(i));
  }
  const pb::FileDescriptor* Shown(const pb::FileDescriptor* file) const {
    return file != nullptr && files.count(file) ? file : nullptr;
  }
};

namespace {

// One reflection version; v1 and v1alpha have the same messages.
template <typename Service, typename Request, typename Response>
class ReflectionVersion final : public Service {
 public:
  ReflectionVersion(const ReflectionService::Index* index, const TokenAuthenticator* auth)
      : index_(index), auth_(auth) {}

  grpc::Status ServerReflectionInfo(grpc::ServerContext* context,
                                    grpc::ServerReaderWriter<Response, Request>* stream) override {
    if (absl::Status s = auth_->Authorize(*context, Scope::kRead).status(); !s.ok()) return ToGrpcStatus(s);
    std::set<const pb::FileDescriptor*> sent;  // Imports go once per stream, as gRPC's own reflection does.
    Request request;
    while (stream->Read(&request)) {
      Response response;
      Answer(request, &sent, &response);
      if (!stream->Write(response)) break;
    }
    return grpc::Status::OK;
  }

 private:
  void Answer(const Request& request, std::set<const pb::FileDescriptor*>* sent, Response* response) const {
    response->set_valid_host(request.host());
    *response->mutable_original_request() = request;
    const pb::DescriptorPool& pool = *index_->pool;
    switch (request.message_request_case()) {
      case Request::kFileByFilename: {
        const pb::FileDescriptor* file = index_->Shown(pool.FindFileByName(request.file_by_filename()));
        if (file == nullptr) return NotFound("file", request.file_by_filename(), response);
        return AddFile(file, sent, response);
      }
      case Request::kFileContainingSymbol: {
        const pb::FileDescriptor* file = index_->Shown(pool.FindFileContainingSymbol(request.file_containing_symbol()));
        if (file == nullptr) return NotFound("symbol", request.file_containing_symbol(), response);
        return AddFile(file, sent, response);
      }
      case Request::kFileContainingExtension: {
        const auto& which = request.file_containing_extension();
        const pb::Descriptor* type = pool.FindMessageTypeByName(which.containing_type());
        const pb::FieldDescriptor* extension =
            type == nullptr ? nullptr : pool.FindExtensionByNumber(type, which.extension_number());
        const pb::FileDescriptor* file = extension == nullptr ? nullptr : index_->Shown(extension->file());
        if (file == nullptr) {
          return NotFound("extension", absl::StrCat(which.containing_type(), " ", which.extension_number()), response);
        }
        return AddFile(file, sent, response);
      }
      case Request::kAllExtensionNumbersOfType: {
        const pb::Descriptor* type = pool.FindMessageTypeByName(request.all_extension_numbers_of_type());
        if (type == nullptr || index_->Shown(type->file()) == nullptr) {
          return NotFound("type", request.all_extension_numbers_of_type(), response);
        }
        auto* numbers = response->mutable_all_extension_numbers_response();
        numbers->set_base_type_name(type->full_name());
        std::vector<const pb::FieldDescriptor*> extensions;
        pool.FindAllExtensions(type, &extensions);
        for (const pb::FieldDescriptor* e : extensions) {
          if (index_->Shown(e->file()) != nullptr) numbers->add_extension_number(e->number());
        }
        return;
      }
      case Request::kListServices:
        for (const std::string& name : index_->services) {
          response->mutable_list_services_response()->add_service()->set_name(name);
        }
        return;
      default:
        response->mutable_error_response()->set_error_code(grpc::StatusCode::INVALID_ARGUMENT);
        response->mutable_error_response()->set_error_message("the request asks nothing (no message_request set)");
        return;
    }
  }

  // `file`, and whatever it imports that this stream has not been sent yet.
  static void AddFile(const pb::FileDescriptor* file, std::set<const pb::FileDescriptor*>* sent, Response* response) {
    sent->insert(file);
    Append(file, response);
    AddImports(file, sent, response);
  }
  static void AddImports(const pb::FileDescriptor* file, std::set<const pb::FileDescriptor*>* sent,
                         Response* response) {
    for (int i = 0; i < file->dependency_count(); ++i) {
      const pb::FileDescriptor* import = file->dependency(i);
      if (!sent->insert(import).second) continue;
      Append(import, response);
      AddImports(import, sent, response);
    }
  }
  static void Append(const pb::FileDescriptor* file, Response* response) {
    pb::FileDescriptorProto proto;
    file->CopyTo(&proto);
    proto.SerializeToString(response->mutable_file_descriptor_response()->add_file_descriptor_proto());
  }

  static void NotFound(const char* what, const std::string& name, Response* response) {
    response->mutable_error_response()->set_error_code(grpc::StatusCode::NOT_FOUND);
    response->mutable_error_response()->set_error_message(
        absl::StrCat(what, " not found: ", SafeText(name), " (this server shows the files of its own services)"));
  }

  const ReflectionService::Index* index_;
  const TokenAuthenticator* auth_;
};

using V1 = ReflectionVersion<grpc::reflection::v1::ServerReflection::Service,
                             grpc::reflection::v1::ServerReflectionRequest,
                             grpc::reflection::v1::ServerReflectionResponse>;
using V1Alpha = ReflectionVersion<grpc::reflection::v1alpha::ServerReflection::Service,
                                  grpc::reflection::v1alpha::ServerReflectionRequest,
                                  grpc::reflection::v1alpha::ServerReflectionResponse>;

}  // namespace

ReflectionService::ReflectionService() : index_(std::make_unique<Index>()) {}
ReflectionService::~ReflectionService() = default;

absl::StatusOr<std::unique_ptr<ReflectionService>> ReflectionService::Create(
    const std::vector<std::string>& services, const TokenAuthenticator* auth) {
  // gRPC's health service is built without the generated health messages and
  // the server never uses them, so nothing would link their descriptor into
  // the pool; naming it here does.
  (void)grpc::health::v1::HealthCheckRequest::descriptor();
  std::unique_ptr<ReflectionService> reflection(new ReflectionService());
  Index& index = *reflection->index_;
  std::vector<std::string> names = services;
  names.push_back(grpc::reflection::v1::ServerReflection::service_full_name());
  names.push_back(grpc::reflection::v1alpha::ServerReflection::service_full_name());
  for (const std::string& name : names) {
    const pb::ServiceDescriptor* service = index.pool->FindServiceByName(name);
    if (service == nullptr) {
      return absl::InternalError(absl::StrCat("reflection: service ", name, " has no descriptor in this binary"));
    }
    index.AddFile(service->file());
    index.services.push_back(name);
  }
  std::sort(index.services.begin(), index.services.end());
  reflection->v1_ = std::make_unique<V1>(reflection->index_.get(), auth);
  reflection->v1alpha_ = std::make_unique<V1Alpha>(reflection->index_.get(), auth);
  return reflection;
}

void ReflectionService::RegisterOn(grpc::ServerBuilder* builder) {
  builder->RegisterService(v1_.get());
  builder->RegisterService(v1alpha_.get());
}

}  // namespace motionprior::server
