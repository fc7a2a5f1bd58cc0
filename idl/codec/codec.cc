// The field tables below are the whole JSON <-> IDL mapping: one line per documented key, in
// `Visit` functions that the encoder and the decoder both walk.
#include "codec/codec.h"

#include <type_traits>

namespace rdesign::idl_codec {
namespace {

using nlohmann::json;

std::string EscapeToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

// ---- field tables ------------------------------------------------------------------------

template <typename V> void Visit(V& v, idl::FrequencyGridSpec& x) {
  v("min", x.min());
  v("max", x.max());
  v("count", x.count());
  v("spacing", x.spacing());
}
template <typename V> void Visit(V& v, idl::FrdExperiment& x) {
  v("id", x.id());
  v("amplitude", x.amplitude());
  v("re", x.re());
  v("im", x.im());
}
template <typename V> void Visit(V& v, idl::Frd& x) {
  v("format", x.format());
  v("inputs", x.inputs());
  v("outputs", x.outputs());
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("experiments", x.experiments());
}
template <typename V> void Visit(V& v, idl::TransferFunction& x) {
  v("num", x.num());
  v("den", x.den());
}
// weighting
template <typename V> void Visit(V& v, idl::StewartLeg& x) {
  v("KT", x.KT());
  v("L", x.L());
  v("R", x.R());
  v("Ke", x.Ke());
  v("Kc", x.Kc());
  v("Ks", x.Ks());
  v("Kf", x.Kf());
  v("KV", x.KV());
  v("B", x.B());
  v("J", x.J());
}
template <typename V> void Visit(V& v, idl::StewartDidoPlant& x) {
  v("type", x.type());
  v("legs", x.legs());
  v("J12", x.J12());
}
template <typename V> void Visit(V& v, idl::RelativeSpread& x) {
  v("Ke", x.Ke());
  v("KV", x.KV());
  v("Ks", x.Ks());
  v("Kc", x.Kc());
  v("Kf", x.Kf());
  v("J", x.J());
  v("J12", x.J12());
}
template <typename V> void Visit(V& v, idl::Perturbation& x) {
  v("relative", x.relative());
  v("distribution", x.distribution());
  v("count", x.count());
  v("seed", x.seed());
}
template <typename V> void Visit(V& v, idl::WeightingRequestBody& x) {
  v("plant", x.plant());
  v("perturbation", x.perturbation());
  v("experiments", x.experiments());
  v("frequencies_rad_s", x.frequencies_rad_s());
}
template <typename V> void Visit(V& v, idl::OverboundDb& x) {
  v("max", x.max());
  v("mean", x.mean());
}
template <typename V> void Visit(V& v, idl::WeightingBaseline& x) {
  v("kp", x.kp());
  v("b_prime", x.b_prime());
  v("c1", x.c1());
  v("c2", x.c2());
  v("objective", x.objective());
  v("min_margin", x.min_margin());
  v("d", x.d());
}
template <typename V> void Visit(V& v, idl::WeightingResultBody& x) {
  v("kp", x.kp());
  v("b_prime", x.b_prime());
  v("c1", x.c1());
  v("c2", x.c2());
  v("objective", x.objective());
  v("min_margin", x.min_margin());
  v("frequencies_rad_s", x.frequencies_rad_s());
  v("e", x.e());
  v("d", x.d());
  v("Wc", x.Wc());
  v("Wc_overbound_db", x.Wc_overbound_db());
  v("baseline", x.baseline());
}
// placement
template <typename V> void Visit(V& v, idl::ArmPhysical& x) {
  v("EI", x.EI());
  v("rho_a", x.rho_a());
  v("length", x.length());
  v("tip_mass", x.tip_mass());
  v("hub_inertia", x.hub_inertia());
  v("g", x.g());
}
template <typename V> void Visit(V& v, idl::ModalData& x) {
  v("A", x.A());
  v("B", x.B());
  v("phi_e", x.phi_e());
  v("length", x.length());
}
template <typename V> void Visit(V& v, idl::PlacementRequestBody& x) {
  v("arm", x.arm());
  v("modal", x.modal());
  v("tip_mass_range", x.tip_mass_range());
  v("EI_range", x.EI_range());
  v("modes", x.modes());
  v("objective", x.objective());
}
template <typename V> void Visit(V& v, idl::SwitchingCoefficients& x) {
  v("k", x.k());
  v("p0", x.p0());
  v("pb0", x.pb0());
  v("p", x.p());
  v("pb", x.pb());
}
template <typename V> void Visit(V& v, idl::NominalModal& x) {
  v("A", x.A());
  v("B", x.B());
  v("phi_e", x.phi_e());
  v("h", x.h());
  v("beta", x.beta());
  v("length", x.length());
}
template <typename V> void Visit(V& v, idl::MonteCarloCheck& x) {
  v("samples", x.samples());
  v("stable_fraction", x.stable_fraction());
  v("worst_abscissa", x.worst_abscissa());
}
template <typename V> void Visit(V& v, idl::PlacementVerification& x) {
  v("max_pole_error", x.max_pole_error());
  v("monte_carlo", x.monte_carlo());
}
template <typename V> void Visit(V& v, idl::PlacementResultBody& x) {
  v("poles", x.poles());
  v("coefficients", x.coefficients());
  v("modal", x.modal());
  v("verification", x.verification());
}
// diagnose
template <typename V> void Visit(V& v, idl::DiagnoseRequestBody& x) { v("measured", x.measured()); }
template <typename V> void Visit(V&, NoBody&) {}

// Structs that have a field table.
template <typename T, typename = void> struct HasTable : std::false_type {};
struct Probe {
  template <typename F> void operator()(const char*, F&) {}
};
template <typename T>
struct HasTable<T, std::void_t<decltype(Visit(std::declval<Probe&>(), std::declval<T&>()))>>
    : std::true_type {};

// ---- encode: JSON -> IDL (true: typed; false: the caller stores the value as an extension) ---

struct EncodeContext {
  idl::Envelope* envelope;
  void Extend(const std::string& pointer, const json& value) {
    idl::Extension extension;
    extension.pointer(pointer);
    extension.value(ToTree(value));
    envelope->extensions().push_back(std::move(extension));
  }
};

bool EncodeValue(const json& j, const std::string&, double& out, EncodeContext&) {
  if (!j.is_number_float()) return false;
  out = j.get<double>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::int64_t& out, EncodeContext&) {
  if (j.is_number_integer() && !j.is_number_unsigned()) {
    out = j.get<std::int64_t>();
    return true;
  }
  if (j.is_number_unsigned()) {
    // Decode gives back an unsigned for non-negative values (as the parser does).
    const std::uint64_t u = j.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(INT64_MAX)) return false;
    out = static_cast<std::int64_t>(u);
    return true;
  }
  return false;
}
bool EncodeValue(const json& j, const std::string&, std::string& out, EncodeContext&) {
  if (!j.is_string()) return false;
  out = j.get<std::string>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<double>& out, EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    if (!element.is_number_float()) return false;
  }
  out = j.get<std::vector<double>>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, std::vector<std::string>& out,
                 EncodeContext&) {
  if (!j.is_array()) return false;
  for (const auto& element : j) {
    if (!element.is_string()) return false;
  }
  out = j.get<std::vector<std::string>>();
  return true;
}
bool EncodeValue(const json& j, const std::string&, idl::Complex& out, EncodeContext&) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number_float() || !j[1].is_number_float()) {
    return false;
  }
  out.re(j[0].get<double>());
  out.im(j[1].get<double>());
  return true;
}
bool EncodeValue(const json& j, const std::string&, idl::Array3& out, EncodeContext&) {
  if (!j.is_array()) return false;
  const std::size_t n0 = j.size();
  const std::size_t n1 = n0 > 0 && j[0].is_array() ? j[0].size() : 0;
  const std::size_t n2 = n1 > 0 && j[0][0].is_array() ? j[0][0].size() : 0;
  if (n0 == 0 || n1 == 0 || n2 == 0) return false;  // keeps "[]" and ragged data exact
  std::vector<double> values;
  values.reserve(n0 * n1 * n2);
  for (const auto& a : j) {
    if (!a.is_array() || a.size() != n1) return false;
    for (const auto& b : a) {
      if (!b.is_array() || b.size() != n2) return false;
      for (const auto& c : b) {
        if (!c.is_number_float()) return false;
        values.push_back(c.get<double>());
      }
    }
  }
  out.n0(static_cast<std::uint32_t>(n0));
  out.n1(static_cast<std::uint32_t>(n1));
  out.n2(static_cast<std::uint32_t>(n2));
  out.values(std::move(values));
  return true;
}
template <typename S, std::enable_if_t<HasTable<S>::value, int> = 0>
bool EncodeValue(const json& j, const std::string& pointer, S& out, EncodeContext& context);
template <typename S>
bool EncodeValue(const json& j, const std::string& pointer, std::vector<S>& out,
                 EncodeContext& context);
bool EncodeValue(const json& j, const std::string& pointer, idl::Frequencies& out,
                 EncodeContext& context);

// Walks one JSON object against a field table.
class ObjectEncoder {
 public:
  ObjectEncoder(const json& object, std::string pointer, EncodeContext& context)
      : object_(object), pointer_(std::move(pointer)), context_(context) {}

  template <typename F> void operator()(const char* key, F& field) {
    known_.push_back(key);
    const std::string pointer = pointer_ + "/" + EscapeToken(key);
    const auto it = object_.find(key);
    if (it == object_.end()) {
      context_.envelope->absent().push_back(pointer);
      return;
    }
    if (!EncodeValue(*it, pointer, field, context_)) context_.Extend(pointer, *it);
  }

  // Keys the table does not know travel as extensions.
  void Finish() {
    for (const auto& [key, value] : object_.items()) {
      bool known = false;
      for (const auto& k : known_) known = known || k == key;
      if (!known) context_.Extend(pointer_ + "/" + EscapeToken(key), value);
    }
  }

 private:
  const json& object_;
  std::string pointer_;
  EncodeContext& context_;
  std::vector<std::string> known_;
};

template <typename S, std::enable_if_t<HasTable<S>::value, int>>
bool EncodeValue(const json& j, const std::string& pointer, S& out, EncodeContext& context) {
  if (!j.is_object()) return false;
  ObjectEncoder encoder(j, pointer, context);
  Visit(encoder, out);
  encoder.Finish();
  return true;
}
template <typename S>
bool EncodeValue(const json& j, const std::string& pointer, std::vector<S>& out,
                 EncodeContext& context) {
  if (!j.is_array()) return false;
  out.resize(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string element_pointer = pointer + "/" + std::to_string(i);
    if (!EncodeValue(j[i], element_pointer, out[i], context)) context.Extend(element_pointer, j[i]);
  }
  return true;
}
bool EncodeValue(const json& j, const std::string& pointer, idl::Frequencies& out,
                 EncodeContext& context) {
  if (j.is_object()) {
    out.is_grid(true);
    return EncodeValue(j, pointer, out.grid(), context);
  }
  out.is_grid(false);
  return EncodeValue(j, pointer, out.values(), context);
}

// ---- decode: IDL -> JSON ------------------------------------------------------------------

struct DecodeError {
  std::string pointer;
  std::string message;
};

json DecodeValue(const double& x, const std::string&) { return x; }
json DecodeValue(const std::int64_t& x, const std::string&) {
  return x >= 0 ? json(static_cast<std::uint64_t>(x)) : json(x);
}
json DecodeValue(const std::string& x, const std::string&) { return x; }
json DecodeValue(const std::vector<double>& x, const std::string&) { return x; }
json DecodeValue(const std::vector<std::string>& x, const std::string&) { return x; }
json DecodeValue(const idl::Complex& x, const std::string&) { return json::array({x.re(), x.im()}); }
json DecodeValue(const idl::Array3& x, const std::string& pointer) {
  const std::size_t n0 = x.n0(), n1 = x.n1(), n2 = x.n2();
  if (n0 * n1 * n2 != x.values().size()) {
    throw DecodeError{pointer, "Array3 sizes " + std::to_string(n0) + "x" + std::to_string(n1) +
                                   "x" + std::to_string(n2) + " do not match its " +
                                   std::to_string(x.values().size()) + " values"};
  }
  json out = json::array();
  std::size_t k = 0;
  for (std::size_t a = 0; a < n0; ++a) {
    json plane = json::array();
    for (std::size_t b = 0; b < n1; ++b) {
      json row = json::array();
      for (std::size_t c = 0; c < n2; ++c) row.push_back(x.values()[k++]);
      plane.push_back(std::move(row));
    }
    out.push_back(std::move(plane));
  }
  return out;
}
template <typename S, std::enable_if_t<HasTable<S>::value, int> = 0>
json DecodeValue(const S& x, const std::string& pointer);
template <typename S>
json DecodeValue(const std::vector<S>& x, const std::string& pointer);
json DecodeValue(const idl::Frequencies& x, const std::string& pointer);

class ObjectDecoder {
 public:
  explicit ObjectDecoder(std::string pointer) : pointer_(std::move(pointer)) {}
  template <typename F> void operator()(const char* key, F& field) {
    object_[key] = DecodeValue(field, pointer_ + "/" + EscapeToken(key));
  }
  json Take() { return std::move(object_); }

 private:
  std::string pointer_;
  json object_ = json::object();
};

template <typename S, std::enable_if_t<HasTable<S>::value, int>>
json DecodeValue(const S& x, const std::string& pointer) {
  ObjectDecoder decoder(pointer);
  Visit(decoder, const_cast<S&>(x));  // the table is shared with the encoder; read only here
  return decoder.Take();
}
template <typename S>
json DecodeValue(const std::vector<S>& x, const std::string& pointer) {
  json out = json::array();
  for (std::size_t i = 0; i < x.size(); ++i) {
    out.push_back(DecodeValue(x[i], pointer + "/" + std::to_string(i)));
  }
  return out;
}
json DecodeValue(const idl::Frequencies& x, const std::string& pointer) {
  return x.is_grid() ? DecodeValue(x.grid(), pointer) : DecodeValue(x.values(), pointer);
}

}  // namespace

std::string PointerToPath(const std::string& pointer) {
  std::string path = "$";
  std::size_t i = 0;
  while (i < pointer.size()) {
    // pointer[i] == '/'
    std::size_t end = pointer.find('/', i + 1);
    if (end == std::string::npos) end = pointer.size();
    std::string token = pointer.substr(i + 1, end - i - 1);
    std::string unescaped;
    for (std::size_t k = 0; k < token.size(); ++k) {
      if (token[k] == '~' && k + 1 < token.size()) {
        unescaped += token[k + 1] == '1' ? '/' : '~';
        ++k;
      } else {
        unescaped += token[k];
      }
    }
    const bool index = !unescaped.empty() &&
                       unescaped.find_first_not_of("0123456789") == std::string::npos;
    path += index ? "[" + unescaped + "]" : "." + unescaped;
    i = end;
  }
  return path;
}

template <typename Body>
void Encode(const nlohmann::json& document, Body& body, idl::Envelope& envelope) {
  EncodeContext context{&envelope};
  if (!EncodeValue(document, "", body, context)) context.Extend("", document);
}

template <typename Body>
StatusOr<nlohmann::json> Decode(const Body& body, const idl::Envelope& envelope) {
  try {
    json document = DecodeValue(body, "");
    for (const auto& pointer : envelope.absent()) {
      const json::json_pointer p(pointer);
      if (p.empty()) continue;
      const std::string last = p.back();
      json& parent = document.at(p.parent_pointer());
      if (!parent.is_object()) {
        return InvalidArgument(PointerToPath(pointer), "absent-field pointer into a non-object");
      }
      parent.erase(last);
    }
    for (const auto& extension : envelope.extensions()) {
      RDESIGN_ASSIGN_OR_RETURN(json value, FromTree(extension.value()));
      if (extension.pointer().empty()) {
        document = std::move(value);
      } else {
        const json::json_pointer p(extension.pointer());
        json& parent = document[p.parent_pointer()];
        if (parent.is_array()) {
          const std::size_t index = std::stoul(p.back());
          if (index >= parent.size()) {
            return InvalidArgument(PointerToPath(extension.pointer()), "index past the array");
          }
          parent[index] = std::move(value);
        } else if (parent.is_object() || parent.is_null()) {
          parent[p.back()] = std::move(value);
        } else {
          return InvalidArgument(PointerToPath(extension.pointer()), "extension under a scalar");
        }
      }
    }
    return document;
  } catch (const DecodeError& error) {
    return InvalidArgument(PointerToPath(error.pointer), error.message);
  } catch (const std::exception& error) {
    return InvalidArgument("$", std::string("malformed request envelope: ") + error.what());
  }
}

#define RDESIGN_CODEC_INSTANTIATE(Body)                                                  \
  template void Encode<Body>(const nlohmann::json&, Body&, idl::Envelope&);             \
  template StatusOr<nlohmann::json> Decode<Body>(const Body&, const idl::Envelope&);
RDESIGN_CODEC_INSTANTIATE(idl::WeightingRequestBody)
RDESIGN_CODEC_INSTANTIATE(idl::WeightingResultBody)
RDESIGN_CODEC_INSTANTIATE(idl::PlacementRequestBody)
RDESIGN_CODEC_INSTANTIATE(idl::PlacementResultBody)
RDESIGN_CODEC_INSTANTIATE(idl::DiagnoseRequestBody)
RDESIGN_CODEC_INSTANTIATE(NoBody)
#undef RDESIGN_CODEC_INSTANTIATE

}  // namespace rdesign::idl_codec
