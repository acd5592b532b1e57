// The cell YAML: reading it onto a CellConfig (errors name the file, the line and the key) and
// writing one, each key with a comment from its table row.

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <functional>
#include <sstream>

#include "record/detect_yaml.hpp"
#include "service/config.hpp"
#include "vision/detect/detect_params.hpp"

namespace stevedore::service {
namespace {

// Walks a YAML mapping, calling `leaf(path, node)` for every scalar (and for sequences,
// which are errors except where a caller accepts them). Every error is collected with its
// field (the path; "yaml" at the top level), so that one pass reports them all.
void Walk(const YAML::Node& node,
          const std::string& path,
          const std::string& origin,
          const std::function<Status(const std::string&, const YAML::Node&)>& leaf,
          std::vector<std::pair<FieldError, StatusCode>>& errors) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      // A key that is a list or a mapping ("? [a, b]: 1") has no text: as<std::string>() would
      // throw.
      if (!kv.first.IsScalar()) {
        const int line = kv.first.Mark().line;
        errors.push_back({{path.empty() ? "yaml" : path,
                           origin + (line >= 0 ? ":" + std::to_string(line + 1) : "") + ": " +
                               (path.empty() ? "" : path + ": ") + "a key must be a single value"},
                          StatusCode::kInvalidArgument});
        continue;
      }
      const std::string key = kv.first.as<std::string>();
      Walk(kv.second, path.empty() ? key : path + "." + key, origin, leaf, errors);
    }
    return;
  }
  if (Status s = leaf(path, node); !s.ok())
    errors.push_back({{path.empty() ? "yaml" : path, s.message()}, s.code()});
}

std::string Where(const std::string& origin, const YAML::Node& node) {
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on the one-liner.
  const YAML::Mark m = node.Mark();
  std::string out = origin;
  if (m.line >= 0) {
    out += ':';
    out += std::to_string(m.line + 1);
  }
  out += ": ";
  return out;
}

std::string Quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

// "Description. (int [ms], in [1, 600]; default 30)"
std::string Comment(const ParamListing& l) {
  std::string c = l.description + " (" + l.type;
  if (!l.unit.empty()) c += " [" + l.unit + "]";
  if (!l.range.empty() && l.type != "bool") c += (l.type == "enum" ? ": " : ", in ") + l.range;
  c += "; default " + (l.type == "string" ? Quote(l.default_value) : l.default_value) + ")";
  return c;
}

// Writes dotted names as nested YAML, opening and closing sections as the prefix changes.
class NestedWriter {
 public:
  explicit NestedWriter(std::ostringstream& out) : out_(out) {}
  void Put(const std::string& name, const std::string& value, const std::string& comment) {
    std::vector<std::string> parts;
    std::stringstream ss(name);
    for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
    size_t common = 0;
    while (common < open_.size() && common + 1 < parts.size() && open_[common] == parts[common]) {
      ++common;
    }
    open_.resize(common);
    for (size_t k = common; k + 1 < parts.size(); ++k) {
      out_ << std::string(2 * k, ' ') << parts[k] << ":\n";
      open_.push_back(parts[k]);
    }
    const std::string indent(2 * (parts.size() - 1), ' ');
    // Comments wrap at 100 columns, as the code does.
    const size_t width = indent.size() + 2 < 60 ? 100 - indent.size() - 2 : 40;
    std::string line;
    std::stringstream words(comment);
    for (std::string word; words >> word;) {
      if (!line.empty() && line.size() + 1 + word.size() > width) {
        out_ << indent << "# " << line << "\n";
        line.clear();
      }
      line += (line.empty() ? "" : " ") + word;
    }
    if (!line.empty()) out_ << indent << "# " << line << "\n";
    out_ << indent << parts.back() << ": " << value << "\n";
  }
  void Reset() { open_.clear(); }

 private:
  std::ostringstream& out_;
  std::vector<std::string> open_;
};

void PutRows(NestedWriter& w,
             const std::vector<ParamListing>& rows,
             const std::string& prefix,
             bool with_comments) {
  for (const ParamListing& l : rows) {
    const bool quoted = l.type == "string" || l.type == "enum";
    w.Put(prefix + l.name, quoted ? Quote(l.value) : l.value, with_comments ? Comment(l) : "");
  }
}

/// `message` on one line: yaml-cpp quotes the offending character ("unknown escape character:
/// <newline>") and our messages quote values, which may hold any byte of the file; control
/// characters are written as \n, \t or \xNN so that the log and the CLI show one line.
std::string OneLine(const std::string& message) {
  std::string out;
  for (const char ch : message) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c < 0x20 || c == 0x7F) {
      const char hex[] = "0123456789abcdef";
      out += std::string("\\x") + hex[c >> 4] + hex[c & 15];
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace

namespace {

// ApplyYamlAll with each error's status code (ApplyYaml returns the first one's).
std::vector<std::pair<FieldError, StatusCode>> ApplyYamlCoded(
    const std::string& yaml,
    const std::string& origin,
    CellConfig& config,
    std::map<std::string, int>* key_lines) {
  using Coded = std::vector<std::pair<FieldError, StatusCode>>;
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    // The parser stops here: nothing after this line was read, and no field is known.
    return Coded{{{"yaml", OneLine(origin + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg)},
                  StatusCode::kInvalidArgument}};
  }
  if (root.IsNull()) return {};
  if (!root.IsMap())
    return Coded{
        {{"yaml", origin + ": the top level must be a mapping"}, StatusCode::kInvalidArgument}};
  CellConfig& next = config;
  Coded errors;
  Walk(
      root, "", origin,
      [&](const std::string& path, const YAML::Node& node) -> Status {
        if (key_lines && node.Mark().line >= 0) (*key_lines)[path] = node.Mark().line + 1;
        const std::string where = Where(origin, node);
        if (path.rfind("parameter_sets.", 0) == 0) {
          // parameter_sets.NAME.stage.field: value
          const std::string rest = path.substr(15);
          const size_t dot = rest.find('.');
          if (dot == std::string::npos || !node.IsScalar()) {
            return InvalidArgument(where + path +
                                   ": expected parameter_sets.NAME.stage.field: value");
          }
          const std::string set = rest.substr(0, dot);
          const std::string name = CanonicalDetectParamName(rest.substr(dot + 1));
          DetectParams probe;
          if (Status s = SetDetectParam(probe, name, node.Scalar()); !s.ok()) {
            return Status(s.code(), where + "parameter_sets." + set + ": " + s.message());
          }
          auto& list = next.parameter_sets[set];
          std::erase_if(list, [&](const std::string& a) { return a.rfind(name + "=", 0) == 0; });
          list.push_back(name + "=" + node.Scalar());
          return {};
        }
        if (path == "parameter_sets" && node.IsNull()) return {};
        if (path == "catalogue") {
          // A list of {name, width_m, height_m, depth_m, tolerance_m}; replaces the running one.
          return record::ApplyCatalogueYaml(node, origin, next.detect.catalogue);
        }
        if (!node.IsScalar()) {
          return InvalidArgument(where + path + ": expected a single value");
        }
        if (path.rfind("detect.", 0) == 0) {
          Status s = SetDetectParam(next.detect, path.substr(7), node.Scalar());
          if (!s.ok()) return Status(s.code(), where + "detect." + s.message());
          return {};
        }
        const ParamRow<CellConfig>* row = FindParam(CellParamTable(), path);
        if (row == nullptr) return InvalidArgument(where + path + ": unknown field");
        Status s = row->set(next, node.Scalar());
        if (!s.ok()) return Status(s.code(), where + s.message());
        return {};
      },
      errors);
  for (auto& e : errors) e.first.message = OneLine(e.first.message);
  return errors;
}

}  // namespace

std::vector<FieldError> ApplyYamlAll(const std::string& yaml,
                                     const std::string& origin,
                                     CellConfig& config,
                                     std::map<std::string, int>* key_lines) {
  std::vector<FieldError> out;
  for (auto& [e, code] : ApplyYamlCoded(yaml, origin, config, key_lines))
    out.push_back(std::move(e));
  return out;
}

Status ApplyYaml(const std::string& yaml, const std::string& origin, CellConfig& config) {
  CellConfig next = config;
  const auto errors = ApplyYamlCoded(yaml, origin, next, nullptr);
  if (!errors.empty()) return Status(errors.front().second, errors.front().first.message);
  config = std::move(next);
  return {};
}

Expected<CellConfig> LoadConfigFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFound(path + ": cannot open the configuration file");
  std::stringstream text;
  text << in.rdbuf();
  CellConfig config;
  if (Status s = ApplyYaml(text.str(), path, config); !s.ok()) return s;
  if (Status s = config.Validate(); !s.ok()) return Status(s.code(), path + ": " + s.message());
  return config;
}

std::string ToYaml(const CellConfig& config, bool with_comments) {
  std::ostringstream out;
  if (with_comments) {
    out << "# Stevedore cell configuration (stevedored --config FILE). Every key is optional:\n"
           "# an absent key keeps the default shown here. docs/configuration.md explains the\n"
           "# file, docs/parameters.md every key.\n";
  }
  NestedWriter w(out);
  std::vector<ParamListing> cell = ListParams(CellParamTable(), config);
  const ParamListing log_level = cell.back();  // written last, at the top level
  cell.pop_back();
  PutRows(w, cell, "", with_comments);
  w.Reset();
  if (with_comments) {
    out << "# Detection parameters (stage.field, as `stevedore detect --set`); docs/detection.md\n";
  }
  PutRows(w, ListParams(DetectParamTable(), config.detect), "detect.", with_comments);
  w.Reset();
  if (with_comments) {
    out << "# Box catalogue: the carton types of this cell. Faces matching none are not offered "
           "as\n"
           "# picks (merged pairs, half boxes, sacks); a match gives the box depth. Empty: the "
           "gates\n"
           "# fall back to detect.geometry.min/max_size_m.\n"
           "# - {name: \"A\", width_m: 0.40, height_m: 0.30, depth_m: 0.30, tolerance_m: 0.02}\n";
  }
  if (config.detect.catalogue.empty()) {
    out << "catalogue: []\n";
  } else {
    out << "catalogue:\n";
    for (const BoxCatalogueEntry& e : config.detect.catalogue) {
      out << "  - {name: " << Quote(e.name) << ", width_m: " << FormatParamDouble(e.width_m)
          << ", height_m: " << FormatParamDouble(e.height_m)
          << ", depth_m: " << FormatParamDouble(e.depth_m)
          << ", tolerance_m: " << FormatParamDouble(e.tolerance_m) << "}\n";
    }
  }
  if (with_comments) {
    out << "# Named parameter sets (select per request, or by PLC recipe number in name order):\n"
           "# NAME: {stage: {field: value}}, applied on top of detect.\n";
  }
  if (config.parameter_sets.empty()) {
    out << "parameter_sets: {}\n";
  } else {
    for (const auto& [name, assignments] : config.parameter_sets) {
      for (const std::string& a : assignments) {
        const size_t eq = a.find('=');
        w.Put("parameter_sets." + name + "." + a.substr(0, eq), Quote(a.substr(eq + 1)), "");
      }
    }
  }
  w.Reset();
  if (with_comments) out << "# " << Comment(log_level) << "\n";
  out << "log_level: " << Quote(log_level.value) << "\n";
  return out.str();
}

}  // namespace stevedore::service
