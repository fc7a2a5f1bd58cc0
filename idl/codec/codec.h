// JSON <-> typed IDL, format only (no rules: the one validation is the registry's).
//
// Encode puts every documented key into its typed field; a key the JSON lacks is listed in
// `Envelope.absent`, and a value whose JSON type does not fit its field exactly (or a key the
// IDL does not know) goes, unchanged, into `Envelope.extensions` as a typed value tree at its
// JSON pointer. Decode rebuilds exactly the JSON that was encoded (`Decode(Encode(j)) == j`, the
// same number types included), so the service validates and computes on the very document the
// client read, and the client writes the very result the service computed.
//
// A JSON oneOf (diagnose's nominal, uncertainty, measured and its sources) is a struct with a
// discriminator and one member per variant, only the named member filled; a value the format may
// write as null is a Nullable<T> struct {is_null, value}.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rdesign.h"
#include "rdesign/core/status.h"

namespace rdesign::idl_codec {

// A JSON value as a pre-order list of typed nodes, and back. FromTree rejects a malformed tree
// (counts that run past the end, trailing nodes) with INVALID_ARGUMENT at "$".
std::vector<idl::ValueNode> ToTree(const nlohmann::json& value);
StatusOr<nlohmann::json> FromTree(const std::vector<idl::ValueNode>& nodes);

// Body types with a typed mapping. `NoBody` is for kinds that travel in the envelope only.
struct NoBody {};

template <typename Body>
void Encode(const nlohmann::json& document, Body& body, idl::Envelope& envelope);

// Bounds on what one received sample may decode to.
struct DecodeLimits {
  // JSON values (objects, arrays, scalars, array elements) one document may have, typed
  // fields and value trees together. Default 4194304 (2^22): the largest example result has
  // well under 10^5; the typical wire cost of a value is 8 bytes, so this admits any sample a
  // default Fast DDS payload pool would carry while keeping a hostile one to a few hundred MB.
  std::size_t max_nodes = std::size_t{1} << 22;
};

// INVALID_ARGUMENT (at the JSON path of the field) for a sample that is not well formed, e.g.
// an Array3 whose sizes do not describe exactly its values (a 0 size with values, a size
// larger than the value count, a product that is not the count), an extension or absent-field
// pointer that does not parse or leads nowhere, or more than `limits.max_nodes` JSON values.
// Every size is checked against the data present before anything is built; never throws.
template <typename Body>
StatusOr<nlohmann::json> Decode(const Body& body, const idl::Envelope& envelope);
template <typename Body>
StatusOr<nlohmann::json> Decode(const Body& body, const idl::Envelope& envelope,
                                const DecodeLimits& limits);

// Conversions between rdesign::StatusCode and the IDL enum (same numbers).
idl::StatusCode ToIdl(StatusCode code);
StatusCode FromIdl(idl::StatusCode code);

}  // namespace rdesign::idl_codec
