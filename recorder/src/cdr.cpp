// OMG IDL subset parser and CDR (XCDR1 / plain XCDR2) decoder.
#include "qcar/recorder/cdr.h"

#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

namespace qcar::recorder::cdr {

namespace {

struct Token {
  std::string text;
  std::size_t line;
};

std::vector<Token> tokenize(const std::string& s, const std::string& origin) {
  std::vector<Token> out;
  std::size_t line = 1;
  for (std::size_t i = 0; i < s.size();) {
    const char c = s[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else if (c == '/' && i + 1 < s.size() && s[i + 1] == '/') {
      while (i < s.size() && s[i] != '\n') ++i;
    } else if (c == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      const auto end = s.find("*/", i + 2);
      if (end == std::string::npos) throw CdrError(fmt::format("IDL {}: line {}: unterminated comment", origin, line));
      for (std::size_t k = i; k < end; ++k) line += s[k] == '\n';
      i = end + 2;
    } else if (c == '#') {  // preprocessor directive: skipped
      while (i < s.size() && s[i] != '\n') ++i;
    } else if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      std::size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '_')) ++j;
      out.push_back({s.substr(i, j - i), line});
      i = j;
    } else if (std::isdigit(static_cast<unsigned char>(c))) {
      std::size_t j = i;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '.')) ++j;
      out.push_back({s.substr(i, j - i), line});
      i = j;
    } else if (c == ':' && i + 1 < s.size() && s[i + 1] == ':') {
      out.push_back({"::", line});
      i += 2;
    } else if (c == '"') {
      std::size_t j = i + 1;
      while (j < s.size() && s[j] != '"') j += (s[j] == '\\') ? 2 : 1;
      out.push_back({s.substr(i, std::min(j + 1, s.size()) - i), line});
      i = j + 1;
    } else {
      out.push_back({std::string(1, c), line});
      ++i;
    }
  }
  return out;
}

}  // namespace

class Parser {
 public:
  Parser(std::vector<Token> t, const std::string& origin, TypeSet& out) : t_(std::move(t)), origin_(origin), out_(out) {}

  void definitions(const std::string& scope, bool until_brace) {
    while (pos_ < t_.size()) {
      if (until_brace && peek() == "}") return;
      skip_annotations();
      const auto kw = next();
      if (kw == "module") {
        const auto name = ident();
        expect("{");
        definitions(scope + name + "::", true);
        expect("}");
        optional(";");
      } else if (kw == "struct") {
        const auto name = ident();
        if (peek() == ";") {  // forward declaration
          next();
          continue;
        }
        if (peek() == ":") fail("struct inheritance is not supported");
        expect("{");
        StructType st{scope + name, {}};
        while (peek() != "}") member(scope, st);
        expect("}");
        expect(";");
        out_.structs_[st.name] = std::move(st);
      } else if (kw == "enum") {
        EnumType et{scope + ident(), {}};
        expect("{");
        while (true) {
          skip_annotations();
          et.enumerators.push_back(ident());
          if (peek() == ",") {
            next();
            continue;
          }
          break;
        }
        expect("}");
        expect(";");
        out_.enums_[et.name] = std::move(et);
      } else if (kw == "const") {
        while (next() != ";") {
        }
      } else if (kw == ";") {
      } else {
        fail(fmt::format("'{}' is not supported (modules, structs, enums and consts only)", kw));
      }
    }
    if (until_brace) fail("unexpected end of the IDL inside a module");
  }

 private:
  void member(const std::string& scope, StructType& st) {
    skip_annotations();
    Member proto;
    type_spec(scope, proto);
    while (true) {
      Member m = proto;
      m.name = ident();
      while (peek() == "[") {
        next();
        const auto n = next();
        std::size_t v = 0;
        const auto [p, ec] = std::from_chars(n.data(), n.data() + n.size(), v);
        if (ec != std::errc() || p != n.data() + n.size() || v == 0)
          fail(fmt::format("array bound '{}' of '{}' must be a positive integer literal", n, m.name), true);
        m.dims.push_back(v);
        expect("]");
      }
      st.members.push_back(std::move(m));
      if (peek() == ",") {
        next();
        continue;
      }
      break;
    }
    expect(";");
  }

  void type_spec(const std::string& scope, Member& m) {
    const auto w = next();
    if (w == "unsigned") {
      const auto w2 = next();
      if (w2 == "short") m.kind = Kind::UInt16;
      else if (w2 == "long" && peek() == "long") { next(); m.kind = Kind::UInt64; }
      else if (w2 == "long") m.kind = Kind::UInt32;
      else fail(fmt::format("'unsigned {}' is not a type", w2));
    } else if (w == "long") {
      if (peek() == "long") { next(); m.kind = Kind::Int64; }
      else if (peek() == "double") fail("'long double' is not supported");
      else m.kind = Kind::Int32;
    } else if (w == "short") m.kind = Kind::Int16;
    else if (w == "double") m.kind = Kind::Float64;
    else if (w == "float") m.kind = Kind::Float32;
    else if (w == "boolean") m.kind = Kind::Bool;
    else if (w == "octet") m.kind = Kind::Octet;
    else if (w == "char") m.kind = Kind::Char;
    else if (w == "int8") m.kind = Kind::Int8;
    else if (w == "uint8") m.kind = Kind::UInt8;
    else if (w == "int16") m.kind = Kind::Int16;
    else if (w == "uint16") m.kind = Kind::UInt16;
    else if (w == "int32") m.kind = Kind::Int32;
    else if (w == "uint32") m.kind = Kind::UInt32;
    else if (w == "int64") m.kind = Kind::Int64;
    else if (w == "uint64") m.kind = Kind::UInt64;
    else if (w == "string") {
      m.kind = Kind::String;
      if (peek() == "<") {
        next();
        next();  // the bound (not enforced when decoding)
        expect(">");
      }
    } else if (w == "sequence") {
      expect("<");
      auto e = std::make_shared<Member>();
      type_spec(scope, *e);
      if (peek() == ",") {
        next();
        next();  // the bound (not enforced when decoding)
      }
      expect(">");
      m.kind = Kind::Sequence;
      m.element = std::move(e);
    } else if (w == "wstring" || w == "wchar" || w == "any" || w == "map" || w == "fixed")
      fail(fmt::format("member type '{}' is not supported", w), true);
    else {
      // Scoped name of an enum or struct, resolved from the innermost scope outwards.
      std::string name = w == "::" ? ident() : w;
      while (peek() == "::") {
        next();
        name += "::" + ident();
      }
      m.type = resolve(scope, name);
      m.kind = out_.enums_.count(m.type) ? Kind::Enum : Kind::Struct;
    }
  }

  std::string resolve(std::string scope, const std::string& name) {
    while (true) {
      const auto full = scope + name;
      if (out_.structs_.count(full) || out_.enums_.count(full)) return full;
      if (scope.empty()) break;
      scope.resize(scope.size() - 2);
      const auto cut = scope.rfind("::");
      scope = cut == std::string::npos ? std::string() : scope.substr(0, cut + 2);
    }
    fail(fmt::format("unknown type '{}'", name));
  }

  void skip_annotations() {
    while (peek() == "@") {
      next();
      ident();
      if (peek() == "(") {
        int depth = 0;
        do {
          const auto t = next();
          depth += t == "(" ? 1 : t == ")" ? -1 : 0;
        } while (depth > 0);
      }
    }
  }
  std::string peek() const { return pos_ < t_.size() ? t_[pos_].text : std::string(); }
  std::string next() {
    if (pos_ >= t_.size()) fail("unexpected end of the IDL");
    return t_[pos_++].text;
  }
  std::string ident() {
    const auto t = next();
    if (t.empty() || !(std::isalpha(static_cast<unsigned char>(t[0])) || t[0] == '_'))
      fail(fmt::format("expected a name, found '{}'", t), true);
    return t;
  }
  void expect(const char* s) {
    const auto t = next();
    if (t != s) fail(fmt::format("expected '{}', found '{}'", s, t), true);
  }
  void optional(const char* s) {
    if (peek() == s) next();
  }
  [[noreturn]] void fail(const std::string& what, bool previous = false) const {
    std::size_t at = previous && pos_ > 0 ? pos_ - 1 : pos_;
    const std::size_t line = t_.empty() ? 1 : t_[std::min(at, t_.size() - 1)].line;
    throw CdrError(fmt::format("IDL {}: line {}: {}", origin_, line, what));
  }

  std::vector<Token> t_;
  std::size_t pos_ = 0;
  const std::string& origin_;
  TypeSet& out_;
};

TypeSet TypeSet::parse(const std::string& idl, const std::string& origin) {
  TypeSet ts;
  Parser p(tokenize(idl, origin), origin, ts);
  p.definitions("", false);
  return ts;
}

const StructType& TypeSet::find(const std::string& name) const {
  if (const auto it = structs_.find(name); it != structs_.end()) return it->second;
  const StructType* hit = nullptr;
  for (const auto& [full, st] : structs_) {
    const auto cut = full.rfind("::");
    const std::string last = cut == std::string::npos ? full : full.substr(cut + 2);
    if (last == name || (name.size() < full.size() && full.ends_with("::" + name))) {
      if (hit) throw CdrError(fmt::format("IDL type '{}' is ambiguous", name));
      hit = &st;
    }
  }
  if (!hit) throw CdrError(fmt::format("IDL type '{}' is not defined in the schema", name));
  return *hit;
}

namespace {

class Decoder {
 public:
  Decoder(const TypeSet& ts, std::span<const std::uint8_t> body, bool little, std::size_t max_align)
      : ts_(ts), b_(body), little_(little), max_align_(max_align) {}

  void decode(const StructType& st, const std::string& prefix, Fields& out, int depth) {
    if (depth > 32) throw CdrError(fmt::format("CDR: type nesting deeper than 32 at '{}'", prefix));
    for (const auto& m : st.members) {
      const std::string name = prefix + m.name;
      if (m.dims.empty()) {
        value(m, name, out, depth);
        continue;
      }
      std::size_t n = 1;
      for (const auto d : m.dims) {
        if (d > (std::size_t{1} << 24) / n) throw CdrError(fmt::format("CDR: array '{}' is too large", name));
        n *= d;
      }
      Member e = m;
      e.dims.clear();
      elements(e, name, n, out, depth);
    }
  }

 private:
  static bool bytewise(Kind k) { return k == Kind::Octet || k == Kind::UInt8; }

  // n consecutive elements of type e: octets as one hex string, others as name[i].
  void elements(const Member& e, const std::string& name, std::size_t n, Fields& out, int depth) {
    if (bytewise(e.kind)) {
      if (n > b_.size() - pos_)
        throw CdrError(fmt::format("CDR: offset {}: '{}' needs {} bytes, {} left", pos_ + 4, name, n, b_.size() - pos_));
      std::string hex;
      hex.reserve(2 * n);
      for (std::size_t i = 0; i < n; ++i) hex += fmt::format("{:02x}", b_[pos_ + i]);
      pos_ += n;
      out.emplace_back(name, std::move(hex));
      return;
    }
    for (std::size_t i = 0; i < n; ++i) value(e, fmt::format("{}[{}]", name, i), out, depth + 1);
  }

  void value(const Member& m, const std::string& name, Fields& out, int depth) {
    if (depth > 32) throw CdrError(fmt::format("CDR: type nesting deeper than 32 at '{}'", name));
    switch (m.kind) {
      case Kind::Bool: {
        const auto v = uint(1, name);
        if (v > 1) throw CdrError(fmt::format("CDR: offset {}: boolean '{}' is {}, not 0 or 1", pos_ + 3, name, v));
        out.emplace_back(name, v == 1);
        break;
      }
      case Kind::Octet:
      case Kind::Char:
      case Kind::UInt8: out.emplace_back(name, uint(1, name)); break;
      case Kind::Int8: out.emplace_back(name, static_cast<std::int64_t>(static_cast<std::int8_t>(uint(1, name)))); break;
      case Kind::UInt16: out.emplace_back(name, uint(2, name)); break;
      case Kind::Int16: out.emplace_back(name, static_cast<std::int64_t>(static_cast<std::int16_t>(uint(2, name)))); break;
      case Kind::UInt32: out.emplace_back(name, uint(4, name)); break;
      case Kind::Int32: out.emplace_back(name, static_cast<std::int64_t>(static_cast<std::int32_t>(uint(4, name)))); break;
      case Kind::UInt64: out.emplace_back(name, uint(8, name)); break;
      case Kind::Int64: out.emplace_back(name, static_cast<std::int64_t>(uint(8, name))); break;
      case Kind::Float32:
        out.emplace_back(name, static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(uint(4, name)))));
        break;
      case Kind::Float64: out.emplace_back(name, std::bit_cast<double>(uint(8, name))); break;
      case Kind::Enum: {
        const auto v = uint(4, name);
        const auto& e = ts_.enums().at(m.type);
        if (v >= e.enumerators.size())
          throw CdrError(fmt::format("CDR: offset {}: enum '{}' value {} out of range", pos_, name, v));
        out.emplace_back(name, e.enumerators[v]);
        break;
      }
      case Kind::String: {
        const auto n = uint(4, name);  // length including the terminating NUL
        if (n == 0 || n > b_.size() - pos_)
          throw CdrError(fmt::format("CDR: offset {}: string '{}' of length {} does not fit ({} bytes left)", pos_ + 4,
                                     name, n, b_.size() - pos_));
        out.emplace_back(name, std::string(reinterpret_cast<const char*>(b_.data() + pos_), n - 1));
        pos_ += n;
        break;
      }
      case Kind::Struct: decode(ts_.structs().at(m.type), name + ".", out, depth + 1); break;
      case Kind::Sequence: {
        const auto n = uint(4, name);
        // Every element takes at least one byte: a length beyond the payload is malformed.
        if (n > b_.size() - pos_)
          throw CdrError(fmt::format("CDR: offset {}: sequence '{}' of {} elements does not fit ({} bytes left)",
                                     pos_, name, n, b_.size() - pos_));
        elements(*m.element, name, n, out, depth);
        break;
      }
    }
  }

 public:
  std::size_t pos() const { return pos_; }

 private:
  std::uint64_t uint(std::size_t n, const std::string& name) {
    const std::size_t a = std::min(n, max_align_);
    pos_ = (pos_ + a - 1) / a * a;
    if (pos_ > b_.size() || n > b_.size() - pos_)
      throw CdrError(fmt::format("CDR: offset {}: field '{}' needs {} bytes, the payload ends at {}", pos_ + 4, name,
                                 n, b_.size() + 4));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t byte = b_[pos_ + i];
      v |= little_ ? byte << (8 * i) : byte << (8 * (n - 1 - i));
    }
    pos_ += n;
    return v;
  }
  const TypeSet& ts_;
  std::span<const std::uint8_t> b_;
  bool little_;
  std::size_t max_align_;
  std::size_t pos_ = 0;
};

}  // namespace

Fields decode(const TypeSet& types, const StructType& type, std::span<const std::uint8_t> payload) {
  if (payload.size() < 4)
    throw CdrError(fmt::format("CDR: {}-byte payload has no encapsulation header", payload.size()));
  const unsigned rep = (static_cast<unsigned>(payload[0]) << 8) | payload[1];
  bool little = false;
  std::size_t max_align = 8;
  switch (rep) {
    case 0x0000: little = false; break;                  // CDR_BE (XCDR1)
    case 0x0001: little = true; break;                   // CDR_LE (XCDR1)
    case 0x0006: little = false; max_align = 4; break;   // PLAIN_CDR2_BE
    case 0x0007: little = true; max_align = 4; break;    // PLAIN_CDR2_LE
    default:
      throw CdrError(fmt::format("CDR: offset 0: encapsulation 0x{:04x} is not supported (CDR_BE/LE 0x0000/0x0001, "
                                 "PLAIN_CDR2 0x0006/0x0007)", rep));
  }
  Decoder d(types, payload.subspan(4), little, max_align);
  Fields out;
  d.decode(type, "", out, 0);
  return out;
}

double as_double(const Value& v) {
  return std::visit(
      [](const auto& x) -> double {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>) throw CdrError("CDR: a string field is not a number");
        else return static_cast<double>(x);
      },
      v);
}

std::string to_string(const Value& v) {
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::string>) return x;
        else if constexpr (std::is_same_v<T, bool>) return x ? "true" : "false";
        else if constexpr (std::is_same_v<T, double>) {
          if (!std::isfinite(x)) return std::isnan(x) ? "NaN" : (x > 0 ? "Infinity" : "-Infinity");
          char buf[64];
          const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, x);
          return std::string(buf, p);
        } else return std::to_string(x);
      },
      v);
}

}  // namespace qcar::recorder::cdr
