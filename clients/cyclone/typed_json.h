// JSON <-> the Cyclone C samples of idl/rdesign.idl, without a table per type.
//
// Requests go in the envelope only: the whole request JSON as one value tree at the pointer ""
// (idl/codec/codec.h: an extension at "" is the whole document), the typed body left zero.
// The service decodes that to exactly the JSON sent; filling the typed body instead would
// repeat idl/codec's field tables here for no change in what the service computes.
//
// Replies carry the typed result, so it is read back generically: member names and types come
// from the complete XTypes type objects that idlc embeds in each topic descriptor, the member
// offsets from the C layout idlc generates (checked against the descriptor's sample size), and
// the codec's shape rules give the JSON: {is_null, value} structs are null or the value,
// Complex is [re, im], Array3 nested arrays, Frequencies the grid or the values, a struct with
// only `entries` of {key, value} an object; non-negative long longs are unsigned. Then the
// envelope's absent pointers and extensions apply, as in idl_codec::Decode.
#pragma once

#include <dds/dds.h>

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign.h"
#include "rdesign/core/status.h"

namespace rdesign::cyclone {

// The C layout and JSON shape of one IDL type.
struct TypeLayout {
  enum class Kind {
    kBool,
    kInt32,
    kUInt32,
    kInt64,
    kUInt64,
    kDouble,
    kEnum,
    kString,
    kSequence,
    kStruct
  };
  struct Member {
    std::string name;
    std::size_t offset = 0;
    const TypeLayout* type = nullptr;
  };
  Kind kind = Kind::kBool;
  std::size_t size = 0;
  std::size_t align = 1;
  std::string name;                     // qualified name of a struct ("rdesign::idl::Complex")
  std::vector<Member> members;          // kStruct
  const TypeLayout* element = nullptr;  // kSequence
};

// Layouts of a topic's type and everything it contains, from the participant's type library.
class TypeLibrary {
 public:
  // The layout of `topic`'s type; INTERNAL when Cyclone has no type object for it or the
  // computed size differs from `descriptor`'s (a layout rule this code does not know).
  static StatusOr<std::unique_ptr<TypeLibrary>> ForTopic(dds_entity_t topic,
                                                         const dds_topic_descriptor_t& descriptor);
  const TypeLayout& root() const { return *root_; }
  // The member `name` of the root struct; nullptr if there is none.
  const TypeLayout::Member* RootMember(const std::string& name) const;

 private:
  StatusOr<const TypeLayout*> Resolve(const void* type_identifier);
  dds_entity_t entity_ = 0;
  std::map<std::string, std::unique_ptr<TypeLayout>> structs_;  // by equivalence hash
  std::vector<std::unique_ptr<TypeLayout>> others_;
  const TypeLayout* root_ = nullptr;
};

// The JSON the codec would give for the value of `type` at `data` (INVALID_ARGUMENT, at the
// JSON path, for a malformed Array3).
StatusOr<nlohmann::json> DecodeSample(const TypeLayout& type, const void* data);

// Applies the envelope to a decoded body (absent fields removed, extensions placed).
StatusOr<nlohmann::json> ApplyEnvelope(nlohmann::json document,
                                       const rdesign_idl_Envelope& envelope);

// A request's envelope holding the whole document at "". Owns the memory the C structs point
// into; keep it alive until the sample is written.
class EnvelopeForDocument {
 public:
  explicit EnvelopeForDocument(const nlohmann::json& document);
  EnvelopeForDocument(const EnvelopeForDocument&) = delete;
  EnvelopeForDocument& operator=(const EnvelopeForDocument&) = delete;
  const rdesign_idl_Envelope& envelope() const { return envelope_; }

 private:
  void Append(const nlohmann::json& value, const std::string& key);
  std::vector<rdesign_idl_ValueNode> nodes_;
  std::vector<std::unique_ptr<std::string>> strings_;  // stable c_str() for the nodes
  rdesign_idl_Extension extension_{};
  rdesign_idl_Envelope envelope_{};
};

}  // namespace rdesign::cyclone
