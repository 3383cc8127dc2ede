#pragma once
// Decoding CDR messages from the OMG IDL text embedded in an MCAP schema
// (encoding "omgidl"), so `qcar record cat|export` need no generated code
// and follow the file's own types.
//
// Supported IDL: modules, structs (members of primitive, string<N>, enum,
// struct or sequence<T[,N]> type, fixed arrays `T a[N][M]`; several
// declarators per member; annotations such as @key are skipped), enums,
// consts, comments. Unions, typedefs and inheritance are refused with a
// clear error. Octet sequences/arrays decode to one hex string, other
// sequences/arrays to one field per element, "name[i]".
// Supported payloads: the 4-byte encapsulation header then the body, in
// XCDR1 (CDR_BE 0x0000 / CDR_LE 0x0001: primitives aligned to their size)
// or XCDR2 plain (0x0006 / 0x0007: alignment capped at 4), measured from the
// start of the body.

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace qcar::recorder::cdr {

class CdrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Kind { Bool, Octet, Char, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Float32, Float64,
                  String, Enum, Struct, Sequence };

struct Member {
  std::string name;
  Kind kind = Kind::Float64;
  std::string type;                      ///< fully qualified name for Enum / Struct
  std::shared_ptr<const Member> element; ///< for Sequence: the element type
  std::vector<std::size_t> dims;         ///< fixed array dimensions, outermost first
};

struct StructType {
  std::string name;  ///< fully qualified, e.g. "qcar::msg::Measurement"
  std::vector<Member> members;
};

struct EnumType {
  std::string name;
  std::vector<std::string> enumerators;
};

/// The types of one IDL text.
class TypeSet {
 public:
  /// Parses `idl`; throws CdrError naming `origin` and the line.
  static TypeSet parse(const std::string& idl, const std::string& origin = "<idl>");
  /// Finds a struct by fully qualified name ("a::b::C") or, if unique, by its last component.
  const StructType& find(const std::string& name) const;
  const std::map<std::string, StructType>& structs() const { return structs_; }
  const std::map<std::string, EnumType>& enums() const { return enums_; }

 private:
  std::map<std::string, StructType> structs_;
  std::map<std::string, EnumType> enums_;
  friend class Parser;
};

using Value = std::variant<bool, std::int64_t, std::uint64_t, double, std::string>;
/// Decoded fields in declaration order; nested struct members as "outer.inner".
using Fields = std::vector<std::pair<std::string, Value>>;

/// Decodes one message (encapsulation header + body) of `type`; throws
/// CdrError naming the byte offset on a short or malformed payload.
Fields decode(const TypeSet& types, const StructType& type, std::span<const std::uint8_t> payload);

/// A field as double (bool/int/float; throws CdrError for strings).
double as_double(const Value& v);
/// Value as text (JSON-compatible for numbers; strings unquoted).
std::string to_string(const Value& v);

}  // namespace qcar::recorder::cdr
