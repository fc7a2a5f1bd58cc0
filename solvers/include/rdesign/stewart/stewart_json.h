// JSON readers for the Stewart DIDO plant and its perturbation spec: the one place where these
// request fragments are validated (weighting and diagnosis requests both use them). Errors are
// recorded on the cursor with the JSON path of the offending value; check cursor.status()
// before using the returned value.
#pragma once

#include "rdesign/io/json_cursor.h"
#include "rdesign/stewart/dido_plant.h"

namespace rdesign::stewart {

// {"type": "stewart_dido", "legs": [LEG, LEG], "J12": number},
// LEG = {"KT", "L", "R", "Ke", "Kc", "Ks", "Kf", "KV", "B", "J"} (all required, SI units).
// All leg parameters must be finite and > 0, except B >= 0; J12 is any finite number with
// J12^2 < J_1 J_2 (positive-definite inertia matrix; the error is at the J12 path).
DidoPlant ReadStewartPlant(const io::JsonCursor& cursor);

// {"relative": {NAME: spread, ...}, "distribution": "uniform"|"normal", "count": n, "seed": s}.
// NAME is a leg parameter name ("J" = each leg's inertia) or "J12"; absent names are not
// perturbed. These four keys are required; count in [1, 100000], seed an integer in [0, 2^53].
// Optional "legs": "independent" (default: each leg draws its own deltas) | "common" (both legs
// get the same deltas).
PerturbationSpec ReadPerturbationSpec(const io::JsonCursor& cursor);

// Inverse of the readers (used to echo requests and by tests).
nlohmann::json StewartPlantToJson(const DidoPlant& plant);
nlohmann::json PerturbationSpecToJson(const PerturbationSpec& spec);

}  // namespace rdesign::stewart
