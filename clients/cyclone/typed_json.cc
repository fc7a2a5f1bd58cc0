#include "typed_json.h"

#include <dds/ddsi/ddsi_xt_typeinfo.h>

#include <cstring>

#include "codec/array3.h"
#include "rdesign/io/json_cursor.h"

namespace rdesign::cyclone {
namespace {

using nlohmann::json;
using Kind = TypeLayout::Kind;

// Cyclone's dds_typeinfo_t / dds_typeid_t / dds_typeobj_t wrap exactly these XTypes structs
// (dds/ddsi/ddsi_xt_impl.h), which the public header leaves opaque.
const DDS_XTypes_TypeInformation& Information(const dds_typeinfo_t* info) {
  return *reinterpret_cast<const DDS_XTypes_TypeInformation*>(info);
}
const DDS_XTypes_TypeObject& Object(const dds_typeobj_t* object) {
  return *reinterpret_cast<const DDS_XTypes_TypeObject*>(object);
}

std::string HashKey(const DDS_XTypes_TypeIdentifier& id) {
  return std::string(reinterpret_cast<const char*>(id._u.equivalence_hash),
                     sizeof id._u.equivalence_hash);
}

std::size_t AlignUp(std::size_t offset, std::size_t align) {
  return (offset + align - 1) / align * align;
}

std::string EscapeToken(const std::string& key) {
  std::string out;
  for (char c : key) out += c == '~' ? "~0" : c == '/' ? "~1" : std::string(1, c);
  return out;
}

struct DecodeError {
  std::string pointer;
  std::string message;
};

const TypeLayout::Member* FindMember(const TypeLayout& type, const std::string& name) {
  for (const auto& member : type.members) {
    if (member.name == name) return &member;
  }
  return nullptr;
}

template <typename T>
const T& At(const void* data, std::size_t offset = 0) {
  return *reinterpret_cast<const T*>(static_cast<const char*>(data) + offset);
}

json Decode(const TypeLayout& type, const void* data, const std::string& pointer);

json DecodeMember(const TypeLayout& type, const void* data, const std::string& name,
                  const std::string& pointer) {
  const TypeLayout::Member* member = FindMember(type, name);
  return Decode(*member->type, static_cast<const char*>(data) + member->offset, pointer);
}

bool HasExactly(const TypeLayout& type, std::initializer_list<const char*> names) {
  if (type.members.size() != names.size()) return false;
  std::size_t i = 0;
  for (const char* name : names) {
    if (type.members[i++].name != name) return false;
  }
  return true;
}

json DecodeArray3(const TypeLayout& type, const void* data, const std::string& pointer) {
  const std::size_t n0 = At<std::uint32_t>(data, FindMember(type, "n0")->offset);
  const std::size_t n1 = At<std::uint32_t>(data, FindMember(type, "n1")->offset);
  const std::size_t n2 = At<std::uint32_t>(data, FindMember(type, "n2")->offset);
  const auto& values = At<dds_sequence_double>(data, FindMember(type, "values")->offset);
  if (auto why = idl_codec::Array3SizeError(n0, n1, n2, values._length)) {
    throw DecodeError{pointer, *why};
  }
  return idl_codec::Array3ToJson(n0, n1, n2, values._buffer);
}

json DecodeStruct(const TypeLayout& type, const void* data, const std::string& pointer) {
  if (type.name == "rdesign::idl::Complex") {
    return json::array(
        {At<double>(data, type.members[0].offset), At<double>(data, type.members[1].offset)});
  }
  if (type.name == "rdesign::idl::Array3") return DecodeArray3(type, data, pointer);
  if (type.name == "rdesign::idl::Frequencies") {
    const bool is_grid = At<bool>(data, FindMember(type, "is_grid")->offset);
    return DecodeMember(type, data, is_grid ? "grid" : "values", pointer);
  }
  if (HasExactly(type, {"is_null", "value"})) {
    if (At<bool>(data, type.members[0].offset)) return nullptr;
    return DecodeMember(type, data, "value", pointer);
  }
  if (HasExactly(type, {"entries"}) && type.members[0].type->kind == Kind::kSequence &&
      HasExactly(*type.members[0].type->element, {"key", "value"})) {
    const TypeLayout& entry = *type.members[0].type->element;
    const auto& entries = At<dds_sequence_t>(data, type.members[0].offset);
    json out = json::object();
    for (std::uint32_t i = 0; i < entries._length; ++i) {
      const void* element = reinterpret_cast<const char*>(entries._buffer) + i * entry.size;
      const char* key = At<const char*>(element, entry.members[0].offset);
      const std::string name = key != nullptr ? key : "";
      out[name] = DecodeMember(entry, element, "value", pointer + "/" + EscapeToken(name));
    }
    return out;
  }
  json out = json::object();
  for (const auto& member : type.members) {
    out[member.name] = Decode(*member.type, static_cast<const char*>(data) + member.offset,
                              pointer + "/" + EscapeToken(member.name));
  }
  return out;
}

json Decode(const TypeLayout& type, const void* data, const std::string& pointer) {
  switch (type.kind) {
    case Kind::kBool:
      return At<bool>(data);
    case Kind::kInt32:
    case Kind::kEnum:
      return At<std::int32_t>(data);
    case Kind::kUInt32:
      return At<std::uint32_t>(data);
    case Kind::kInt64: {
      const std::int64_t value = At<std::int64_t>(data);
      return value >= 0 ? json(static_cast<std::uint64_t>(value)) : json(value);
    }
    case Kind::kUInt64:
      return At<std::uint64_t>(data);
    case Kind::kDouble:
      return At<double>(data);
    case Kind::kString: {
      const char* text = At<const char*>(data);
      return text != nullptr ? std::string(text) : std::string();
    }
    case Kind::kSequence: {
      const auto& sequence = At<dds_sequence_t>(data);
      json out = json::array();
      for (std::uint32_t i = 0; i < sequence._length; ++i) {
        out.push_back(Decode(
            *type.element, reinterpret_cast<const char*>(sequence._buffer) + i * type.element->size,
            pointer + "/" + std::to_string(i)));
      }
      return out;
    }
    case Kind::kStruct:
      return DecodeStruct(type, data, pointer);
  }
  return nullptr;
}

// Rebuilds the value tree starting at nodes[*next] (idl_codec::FromTree's format).
bool BuildValue(const dds_sequence_rdesign_idl_ValueNode& nodes, std::uint32_t* next, int depth,
                json* out) {
  if (*next >= nodes._length || depth > 256) return false;
  const rdesign_idl_ValueNode& node = nodes._buffer[(*next)++];
  switch (node.kind) {
    case rdesign_idl_VALUE_NULL:
      *out = nullptr;
      return true;
    case rdesign_idl_VALUE_BOOL:
      *out = node.bool_value;
      return true;
    case rdesign_idl_VALUE_INTEGER:
      *out = node.integer_value;
      return true;
    case rdesign_idl_VALUE_UNSIGNED:
      *out = node.unsigned_value;
      return true;
    case rdesign_idl_VALUE_FLOAT:
      *out = node.float_value;
      return true;
    case rdesign_idl_VALUE_STRING:
      *out = std::string(node.string_value != nullptr ? node.string_value : "");
      return true;
    case rdesign_idl_VALUE_ARRAY:
    case rdesign_idl_VALUE_OBJECT: {
      const bool object = node.kind == rdesign_idl_VALUE_OBJECT;
      *out = object ? json::object() : json::array();
      for (std::uint32_t i = 0; i < node.child_count; ++i) {
        const char* key = *next < nodes._length ? nodes._buffer[*next].key : nullptr;
        json child;
        if (!BuildValue(nodes, next, depth + 1, &child)) return false;
        if (object) {
          (*out)[key != nullptr ? key : ""] = std::move(child);
        } else {
          out->push_back(std::move(child));
        }
      }
      return true;
    }
  }
  return false;
}

// The value at `pointer`, never creating anything; throws DecodeError when it leads nowhere.
json& ExistingValue(json& document, const json::json_pointer& pointer, const std::string& text) {
  if (!document.contains(pointer)) throw DecodeError{text, "pointer into a missing member"};
  return document[pointer];
}

}  // namespace

StatusOr<std::unique_ptr<TypeLibrary>> TypeLibrary::ForTopic(
    dds_entity_t topic, const dds_topic_descriptor_t& descriptor) {
  dds_typeinfo_t* info = nullptr;
  if (dds_get_typeinfo(topic, &info) != DDS_RETCODE_OK) {
    return InternalError(std::string("Cyclone has no type information for ") +
                         descriptor.m_typename);
  }
  auto library = std::unique_ptr<TypeLibrary>(new TypeLibrary());
  library->entity_ = topic;
  auto root = library->Resolve(&Information(info).complete.typeid_with_size.type_id);
  dds_free_typeinfo(info);
  RDESIGN_RETURN_IF_ERROR(root.status());
  library->root_ = *root;
  if (library->root_->size != descriptor.m_size) {
    return InternalError(std::string("the C layout computed for ") + descriptor.m_typename + " (" +
                         std::to_string(library->root_->size) + " bytes) differs from idlc's (" +
                         std::to_string(descriptor.m_size) + " bytes)");
  }
  return library;
}

const TypeLayout::Member* TypeLibrary::RootMember(const std::string& name) const {
  return FindMember(*root_, name);
}

StatusOr<const TypeLayout*> TypeLibrary::Resolve(const void* type_identifier) {
  const auto& id = *static_cast<const DDS_XTypes_TypeIdentifier*>(type_identifier);
  const auto primitive = [&](Kind kind, std::size_t size) {
    auto layout = std::make_unique<TypeLayout>();
    layout->kind = kind;
    layout->size = layout->align = size;
    others_.push_back(std::move(layout));
    return others_.back().get();
  };
  switch (id._d) {
    case DDS_XTypes_TK_BOOLEAN:
      return primitive(Kind::kBool, 1);
    case DDS_XTypes_TK_INT32:
      return primitive(Kind::kInt32, 4);
    case DDS_XTypes_TK_UINT32:
      return primitive(Kind::kUInt32, 4);
    case DDS_XTypes_TK_INT64:
      return primitive(Kind::kInt64, 8);
    case DDS_XTypes_TK_UINT64:
      return primitive(Kind::kUInt64, 8);
    case DDS_XTypes_TK_FLOAT64:
      return primitive(Kind::kDouble, 8);
    case DDS_XTypes_TI_STRING8_SMALL:
    case DDS_XTypes_TI_STRING8_LARGE:
      if ((id._d == DDS_XTypes_TI_STRING8_SMALL ? id._u.string_sdefn.bound
                                                : id._u.string_ldefn.bound) != 0) {
        return InternalError("bounded strings (char arrays in C) are not in rdesign.idl");
      }
      return primitive(Kind::kString, sizeof(char*));
    case DDS_XTypes_TI_PLAIN_SEQUENCE_SMALL:
    case DDS_XTypes_TI_PLAIN_SEQUENCE_LARGE: {
      const DDS_XTypes_TypeIdentifier* element_id = id._d == DDS_XTypes_TI_PLAIN_SEQUENCE_SMALL
                                                        ? id._u.seq_sdefn.element_identifier
                                                        : id._u.seq_ldefn.element_identifier;
      RDESIGN_ASSIGN_OR_RETURN(const TypeLayout* element, Resolve(element_id));
      TypeLayout* layout = primitive(Kind::kSequence, sizeof(dds_sequence_t));
      layout->align = alignof(dds_sequence_t);
      layout->element = element;
      return static_cast<const TypeLayout*>(layout);
    }
    case DDS_XTypes_EK_COMPLETE:
      break;
    default:
      return InternalError("type kind " + std::to_string(id._d) + " is not in rdesign.idl");
  }
  const std::string key = HashKey(id);
  if (auto it = structs_.find(key); it != structs_.end()) return it->second.get();
  dds_typeobj_t* object = nullptr;
  if (dds_get_typeobj(entity_, reinterpret_cast<const dds_typeid_t*>(&id), 0, &object) !=
      DDS_RETCODE_OK) {
    return InternalError("Cyclone cannot resolve a type object of rdesign.idl");
  }
  const DDS_XTypes_CompleteTypeObject& complete = Object(object)._u.complete;
  auto layout = std::make_unique<TypeLayout>();
  Status status = Status::Ok();
  if (complete._d == DDS_XTypes_TK_ENUM) {
    layout->kind = Kind::kEnum;
    layout->size = layout->align = sizeof(std::int32_t);  // idlc: a C enum
  } else if (complete._d == DDS_XTypes_TK_STRUCTURE) {
    const DDS_XTypes_CompleteStructType& type = complete._u.struct_type;
    layout->kind = Kind::kStruct;
    layout->name = type.header.detail.type_name;
    std::size_t offset = 0;
    for (std::uint32_t i = 0; i < type.member_seq._length && status.ok(); ++i) {
      const DDS_XTypes_CompleteStructMember& m = type.member_seq._buffer[i];
      auto member_type = Resolve(&m.common.member_type_id);
      if (!member_type.ok()) {
        status = member_type.status();
        break;
      }
      offset = AlignUp(offset, (*member_type)->align);
      layout->members.push_back({m.detail.name, offset, *member_type});
      offset += (*member_type)->size;
      layout->align = std::max(layout->align, (*member_type)->align);
    }
    layout->size = AlignUp(offset, layout->align);
  } else {
    status = InternalError("type kind " + std::to_string(complete._d) + " is not in rdesign.idl");
  }
  dds_free_typeobj(object);
  RDESIGN_RETURN_IF_ERROR(status);
  const TypeLayout* raw = layout.get();
  structs_[key] = std::move(layout);
  return raw;
}

StatusOr<json> DecodeSample(const TypeLayout& type, const void* data) {
  try {
    return Decode(type, data, "");
  } catch (const DecodeError& error) {
    return InvalidArgument(io::JsonPointerToPath(error.pointer), error.message);
  }
}

StatusOr<json> ApplyEnvelope(json document, const rdesign_idl_Envelope& envelope) {
  try {
    for (std::uint32_t i = 0; i < envelope.absent._length; ++i) {
      const std::string text = envelope.absent._buffer[i] ? envelope.absent._buffer[i] : "";
      const json::json_pointer pointer(text);
      if (pointer.empty()) continue;
      json& parent = ExistingValue(document, pointer.parent_pointer(), text);
      if (!parent.is_object()) throw DecodeError{text, "absent-field pointer into a non-object"};
      parent.erase(pointer.back());
    }
    for (std::uint32_t i = 0; i < envelope.extensions._length; ++i) {
      const rdesign_idl_Extension& extension = envelope.extensions._buffer[i];
      const std::string text = extension.pointer != nullptr ? extension.pointer : "";
      json value;
      std::uint32_t next = 0;
      if (!BuildValue(extension.value, &next, 0, &value) || next != extension.value._length) {
        throw DecodeError{text, "malformed value tree"};
      }
      if (text.empty()) {
        document = std::move(value);
        continue;
      }
      const json::json_pointer pointer(text);
      json& parent = ExistingValue(document, pointer.parent_pointer(), text);
      if (parent.is_array()) {
        const std::string& token = pointer.back();
        if (token.empty() || token.find_first_not_of("0123456789") != std::string::npos ||
            std::stoull(token) >= parent.size()) {
          throw DecodeError{text, "index past the array"};
        }
        parent[std::stoull(token)] = std::move(value);
      } else if (parent.is_object() || parent.is_null()) {
        parent[pointer.back()] = std::move(value);
      } else {
        throw DecodeError{text, "extension under a scalar"};
      }
    }
    return document;
  } catch (const DecodeError& error) {
    return InvalidArgument(io::JsonPointerToPath(error.pointer), error.message);
  } catch (const std::exception& error) {
    return InvalidArgument("$", std::string("malformed reply envelope: ") + error.what());
  }
}

EnvelopeForDocument::EnvelopeForDocument(const json& document) {
  Append(document, "");
  static char root_pointer[] = "";
  extension_.pointer = root_pointer;
  extension_.value._buffer = nodes_.data();
  extension_.value._length = extension_.value._maximum = static_cast<std::uint32_t>(nodes_.size());
  extension_.value._release = false;
  envelope_.extensions._buffer = &extension_;
  envelope_.extensions._length = envelope_.extensions._maximum = 1;
  envelope_.extensions._release = false;
}

void EnvelopeForDocument::Append(const json& value, const std::string& key) {
  const auto text = [this](const std::string& s) {
    strings_.push_back(std::make_unique<std::string>(s));
    return const_cast<char*>(strings_.back()->c_str());
  };
  rdesign_idl_ValueNode node{};
  node.key = text(key);
  node.string_value = text("");
  switch (value.type()) {
    case json::value_t::boolean:
      node.kind = rdesign_idl_VALUE_BOOL;
      node.bool_value = value.get<bool>();
      break;
    case json::value_t::number_integer:
      node.kind = rdesign_idl_VALUE_INTEGER;
      node.integer_value = value.get<std::int64_t>();
      break;
    case json::value_t::number_unsigned:
      node.kind = rdesign_idl_VALUE_UNSIGNED;
      node.unsigned_value = value.get<std::uint64_t>();
      break;
    case json::value_t::number_float:
      node.kind = rdesign_idl_VALUE_FLOAT;
      node.float_value = value.get<double>();
      break;
    case json::value_t::string:
      node.kind = rdesign_idl_VALUE_STRING;
      node.string_value = text(value.get<std::string>());
      break;
    case json::value_t::array:
    case json::value_t::object:
      node.kind = value.is_array() ? rdesign_idl_VALUE_ARRAY : rdesign_idl_VALUE_OBJECT;
      node.child_count = static_cast<std::uint32_t>(value.size());
      nodes_.push_back(node);
      for (const auto& [member_key, member] : value.items()) {
        Append(member, value.is_array() ? std::string() : member_key);
      }
      return;
    default:
      node.kind = rdesign_idl_VALUE_NULL;
      break;
  }
  nodes_.push_back(node);
}

}  // namespace rdesign::cyclone
