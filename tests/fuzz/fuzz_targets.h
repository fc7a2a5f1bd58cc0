// The request-decoding fuzz targets, shared by the libFuzzer binaries (clang) and the corpus
// replay test (g++). Each returns normally for every input; a broken invariant aborts.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rdesign::fuzz {

// JSON path: bytes -> io::ParseJsonText -> io::ValidateDesign for every registered kind.
// Invariants: a failure is a clear error (INVALID_ARGUMENT/INFEASIBLE with a message; an
// INVALID_ARGUMENT names a JSON path starting with "$"); an unknown kind is INVALID_ARGUMENT;
// the IDL codec rebuilds every parsed document exactly (Decode(Encode(j)) == j) for each body.
void FuzzJsonRequest(const uint8_t* data, size_t size);

// IDL path: byte 0 picks the request type (weighting, placement, diagnose, generic), the rest is
// the CDR sample as it arrives from the wire -> PubSubType::deserialize -> idl_codec::Decode ->
// io::ValidateDesign(kind). Same invariants on the errors.
void FuzzIdlRequest(const uint8_t* data, size_t size);

}  // namespace rdesign::fuzz
