#include <cstddef>

#include "codec/codec.h"

namespace rdesign::idl_codec {
namespace {

void Append(const nlohmann::json& value, const std::string& key,
            std::vector<idl::ValueNode>& nodes) {
  idl::ValueNode node;
  node.key(key);
  switch (value.type()) {
    case nlohmann::json::value_t::null:
    case nlohmann::json::value_t::discarded:
      node.kind(idl::VALUE_NULL);
      break;
    case nlohmann::json::value_t::boolean:
      node.kind(idl::VALUE_BOOL);
      node.bool_value(value.get<bool>());
      break;
    case nlohmann::json::value_t::number_integer:
      node.kind(idl::VALUE_INTEGER);
      node.integer_value(value.get<std::int64_t>());
      break;
    case nlohmann::json::value_t::number_unsigned:
      node.kind(idl::VALUE_UNSIGNED);
      node.unsigned_value(value.get<std::uint64_t>());
      break;
    case nlohmann::json::value_t::number_float:
      node.kind(idl::VALUE_FLOAT);
      node.float_value(value.get<double>());
      break;
    case nlohmann::json::value_t::string:
      node.kind(idl::VALUE_STRING);
      node.string_value(value.get<std::string>());
      break;
    case nlohmann::json::value_t::binary:  // never produced by the parser; carry as null
      node.kind(idl::VALUE_NULL);
      break;
    case nlohmann::json::value_t::array:
      node.kind(idl::VALUE_ARRAY);
      node.child_count(static_cast<std::uint32_t>(value.size()));
      nodes.push_back(std::move(node));
      for (const auto& element : value) Append(element, "", nodes);
      return;
    case nlohmann::json::value_t::object:
      node.kind(idl::VALUE_OBJECT);
      node.child_count(static_cast<std::uint32_t>(value.size()));
      nodes.push_back(std::move(node));
      for (const auto& [member_key, member] : value.items()) Append(member, member_key, nodes);
      return;
  }
  nodes.push_back(std::move(node));
}

// Rebuilds the value starting at nodes[*next]; false for a malformed tree. Depth is bounded
// so that a hostile sample cannot overflow the stack.
bool Build(const std::vector<idl::ValueNode>& nodes, std::size_t* next, int depth,
           nlohmann::json* out) {
  if (*next >= nodes.size() || depth > 256) return false;
  const idl::ValueNode& node = nodes[(*next)++];
  switch (node.kind()) {
    case idl::VALUE_NULL:
      *out = nullptr;
      return true;
    case idl::VALUE_BOOL:
      *out = node.bool_value();
      return true;
    case idl::VALUE_INTEGER:
      *out = node.integer_value();
      return true;
    case idl::VALUE_UNSIGNED:
      *out = node.unsigned_value();
      return true;
    case idl::VALUE_FLOAT:
      *out = node.float_value();
      return true;
    case idl::VALUE_STRING:
      *out = node.string_value();
      return true;
    case idl::VALUE_ARRAY: {
      *out = nlohmann::json::array();
      if (node.child_count() > nodes.size() - *next) return false;
      for (std::uint32_t i = 0; i < node.child_count(); ++i) {
        nlohmann::json element;
        if (!Build(nodes, next, depth + 1, &element)) return false;
        out->push_back(std::move(element));
      }
      return true;
    }
    case idl::VALUE_OBJECT: {
      *out = nlohmann::json::object();
      if (node.child_count() > nodes.size() - *next) return false;
      for (std::uint32_t i = 0; i < node.child_count(); ++i) {
        if (*next >= nodes.size()) return false;
        const std::string key = nodes[*next].key();
        nlohmann::json member;
        if (!Build(nodes, next, depth + 1, &member)) return false;
        (*out)[key] = std::move(member);
      }
      return true;
    }
  }
  return false;
}

}  // namespace

std::vector<idl::ValueNode> ToTree(const nlohmann::json& value) {
  std::vector<idl::ValueNode> nodes;
  Append(value, "", nodes);
  return nodes;
}

StatusOr<nlohmann::json> FromTree(const std::vector<idl::ValueNode>& nodes) {
  nlohmann::json value;
  std::size_t next = 0;
  if (!Build(nodes, &next, 0, &value) || next != nodes.size()) {
    return InvalidArgument("$", "malformed value tree in the request envelope");
  }
  return value;
}

idl::StatusCode ToIdl(StatusCode code) { return static_cast<idl::StatusCode>(code); }
StatusCode FromIdl(idl::StatusCode code) {
  const int number = static_cast<int>(code);
  if (number < 0 || number > static_cast<int>(StatusCode::kShuttingDown)) {
    return StatusCode::kInternal;
  }
  return static_cast<StatusCode>(number);
}

}  // namespace rdesign::idl_codec
