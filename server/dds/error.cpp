#include "dds/error.hpp"

namespace kudaku::dds {
namespace {

std::string describe(std::string_view call, dds_return_t code, std::string_view context) {
  std::string s(call);
  if (!context.empty()) {
    s += '(';
    s += context;
    s += ')';
  }
  s += ": ";
  s += dds_strretcode(code);
  s += " (";
  s += std::to_string(code);
  s += ')';
  return s;
}

}  // namespace

DdsError::DdsError(std::string_view call, dds_return_t code, std::string_view context)
    : std::runtime_error(describe(call, code, context)), call_(call), code_(code) {}

dds_return_t check(dds_return_t rc, std::string_view call, std::string_view context) {
  if (rc < 0) throw DdsError(call, rc, context);
  return rc;
}

dds_entity_t check_entity(dds_entity_t handle, std::string_view call, std::string_view context) {
  // 0 is not a valid handle either; Cyclone never returns it, but a wrapper must not wrap it.
  if (handle <= 0) throw DdsError(call, handle == 0 ? DDS_RETCODE_ERROR : handle, context);
  return handle;
}

}  // namespace kudaku::dds
