#include "calibration_reader.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

namespace artrack::detect::calibration_text {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string unquote(const std::string& s) {
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front())
    return s.substr(1, s.size() - 2);
  return s;
}

bool fail(std::string* error, int line, const std::string& why) {
  if (error) *error = "line " + std::to_string(line) + ": " + why;
  return false;
}

// ---- YAML ----------------------------------------------------------------------------------
// The subset OpenCV writes and a person edits: "%YAML" directives, "---", comments, top-level
// "key: value" lines, a value that is a scalar, a tag (!!opencv-matrix) opening an indented
// block of "key: value" children, or a flow sequence/mapping that may run over several lines.

// The line without its comment: '#' at the start or after a blank, outside quotes.
std::string strip_comment(const std::string& line) {
  char quote = 0;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

// Brackets still open after `text`, tracked across lines of one flow value.
struct Flow {
  std::string open;  // the stack of '[' and '{'
  char quote = 0;
  // False on a closer that does not match.
  bool feed(const std::string& text) {
    for (char c : text) {
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '[' || c == '{') {
        open.push_back(c);
      } else if (c == ']' || c == '}') {
        if (open.empty() || open.back() != (c == ']' ? '[' : '{')) return false;
        open.pop_back();
      }
    }
    return true;
  }
  bool closed() const { return open.empty() && !quote; }
};

// "key: rest" (the colon followed by a blank or the end); false when the line is not that.
bool split_key(const std::string& s, std::string* key, std::string* rest) {
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == ':' && (i + 1 == s.size() || s[i + 1] == ' ' || s[i + 1] == '\t')) {
      *key = unquote(trim(s.substr(0, i)));
      *rest = trim(s.substr(i + 1));
      return !key->empty();
    }
    if (i == 0 && (s[i] == '-' || s[i] == '[' || s[i] == '{')) return false;
  }
  return false;
}

std::optional<Document> parse_yaml(const std::string& text, std::string* error) {
  Document doc;
  std::vector<std::string> lines;
  for (size_t b = 0; b <= text.size();) {
    auto e = text.find('\n', b);
    if (e == std::string::npos) e = text.size();
    std::string line = text.substr(b, e - b);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(std::move(line));
    b = e + 1;
  }
  Entry* top = nullptr;         // the top-level entry whose block we are in
  int child_indent = -1;        // its children's indentation, once seen
  std::string* flow_target = nullptr;  // where a flow value running over lines goes
  Flow flow;
  int flow_line = 0;
  bool started = false;  // a key was seen: directives may no longer come
  for (size_t n = 0; n < lines.size(); ++n) {
    const int line_no = static_cast<int>(n) + 1;
    const std::string content = strip_comment(lines[n]);
    if (flow_target) {
      if (!flow.feed(content)) return fail(error, line_no, "unbalanced ']' or '}'"), std::nullopt;
      flow_target->push_back(' ');
      flow_target->append(trim(content));
      if (flow.closed()) flow_target = nullptr;
      continue;
    }
    const std::string body = trim(content);
    if (body.empty()) continue;
    const size_t indent = content.find_first_not_of(' ');
    if (content[indent] == '\t')
      return fail(error, line_no, "a tab in the indentation (YAML indents with spaces)"),
             std::nullopt;
    // Starts a value: a flow collection to follow over lines if it is not closed here.
    auto take_value = [&](const std::string& value, std::string* target) {
      *target = value;
      if (!value.empty() && (value[0] == '[' || value[0] == '{')) {
        flow = Flow{};
        if (!flow.feed(value)) return fail(error, line_no, "unbalanced ']' or '}'");
        if (!flow.closed()) flow_target = target, flow_line = line_no;
      }
      return true;
    };
    if (indent == 0) {
      if (body[0] == '%') {
        if (started) return fail(error, line_no, "a directive after the first key"), std::nullopt;
        continue;
      }
      if (body == "---") continue;
      if (body == "...") break;
      std::string key, rest;
      if (!split_key(body, &key, &rest))
        return fail(error, line_no, "expected \"name: value\", found \"" + body.substr(0, 40) + "\""),
               std::nullopt;
      started = true;
      if (doc.entries.count(key))
        return fail(error, line_no,
                    key + ": given twice (first on line " +
                        std::to_string(doc.entries[key].line) + ")"),
               std::nullopt;
      top = &doc.entries[key];
      top->line = line_no;
      child_indent = -1;
      if (rest.rfind("!!", 0) == 0) {  // a tag, then the value or a block
        const auto end = rest.find_first_of(" \t");
        top->type = rest.substr(2, end == std::string::npos ? std::string::npos : end - 2);
        rest = end == std::string::npos ? std::string() : trim(rest.substr(end));
      }
      top->is_block = rest.empty();
      if (!take_value(rest, &top->scalar)) return std::nullopt;
      continue;
    }
    if (!top)
      return fail(error, line_no, "an indented line before any \"name: value\" entry"),
             std::nullopt;
    if (!top->is_block) continue;  // a plain scalar's continuation: not a field we read
    if (child_indent < 0) child_indent = static_cast<int>(indent);
    if (static_cast<int>(indent) > child_indent) continue;  // deeper levels are skipped
    if (static_cast<int>(indent) < child_indent)
      return fail(error, line_no, "indentation does not match the lines above it"),
             std::nullopt;
    if (body[0] == '-') continue;  // a block sequence item: not a field we read
    std::string key, rest;
    if (!split_key(body, &key, &rest))
      return fail(error, line_no, "expected \"name: value\", found \"" + body.substr(0, 40) + "\""),
             std::nullopt;
    if (top->children.count(key))
      return fail(error, line_no, key + ": given twice in this entry"), std::nullopt;
    auto& child = top->children[key];
    child.line = line_no;
    if (!take_value(rest, &child.text)) return std::nullopt;
  }
  if (flow_target)
    return fail(error, flow_line, "a '[' or '{' that is never closed"), std::nullopt;
  return doc;
}

// ---- XML -----------------------------------------------------------------------------------
// <opencv_storage> holding one element per entry; a matrix element (type_id="opencv-matrix")
// holds <rows>, <cols>, <dt>, <data>. Declarations, comments and deeper levels are skipped.

std::optional<Document> parse_xml(const std::string& text, std::string* error) {
  Document doc;
  doc.xml = true;
  std::vector<size_t> newlines;
  for (size_t i = 0; i < text.size(); ++i)
    if (text[i] == '\n') newlines.push_back(i);
  auto line_of = [&](size_t pos) {
    return static_cast<int>(std::upper_bound(newlines.begin(), newlines.end(), pos) -
                            newlines.begin()) + 1;
  };
  struct Open {
    std::string name;
    std::string text;
    size_t pos;
  };
  std::vector<Open> stack;
  bool root_seen = false;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t lt = text.find('<', pos);
    const std::string between = text.substr(pos, (lt == std::string::npos ? text.size() : lt) - pos);
    if (stack.empty()) {
      if (!trim(between).empty())
        return fail(error, line_of(pos), "text outside <opencv_storage>"), std::nullopt;
    } else if (stack.size() <= 3) {
      stack.back().text += between;
    }
    if (lt == std::string::npos) break;
    auto skip_to = [&](const char* end) {
      const size_t e = text.find(end, lt);
      if (e == std::string::npos) return std::string::npos;
      return e + std::char_traits<char>::length(end);
    };
    if (text.compare(lt, 2, "<?") == 0 || text.compare(lt, 4, "<!--") == 0 ||
        text.compare(lt, 2, "<!") == 0) {
      const size_t e = text.compare(lt, 2, "<?") == 0    ? skip_to("?>")
                       : text.compare(lt, 4, "<!--") == 0 ? skip_to("-->")
                                                          : skip_to(">");
      if (e == std::string::npos)
        return fail(error, line_of(lt), "a declaration or comment that is never closed"),
               std::nullopt;
      pos = e;
      continue;
    }
    // The tag's end: the first '>' outside quoted attribute values.
    size_t gt = lt + 1;
    char quote = 0;
    for (; gt < text.size(); ++gt) {
      const char c = text[gt];
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '>') {
        break;
      } else if (c == '<') {
        return fail(error, line_of(lt), "a tag that is never closed"), std::nullopt;
      }
    }
    if (gt >= text.size()) return fail(error, line_of(lt), "a tag that is never closed"), std::nullopt;
    std::string tag = text.substr(lt + 1, gt - lt - 1);
    pos = gt + 1;
    if (!tag.empty() && tag[0] == '/') {  // a closing tag
      const std::string name = trim(tag.substr(1));
      if (stack.empty() || stack.back().name != name)
        return fail(error, line_of(lt),
                    "</" + name + "> closes " +
                        (stack.empty() ? std::string("nothing") : "<" + stack.back().name + ">")),
               std::nullopt;
      Open done = std::move(stack.back());
      stack.pop_back();
      if (stack.size() == 1) {  // a top-level entry ends
        Entry& entry = doc.entries[done.name];
        if (!entry.is_block) entry.scalar = trim(done.text);
      } else if (stack.size() == 2) {  // a child of an entry
        auto& parent = doc.entries[stack[1].name];
        parent.is_block = true;
        if (parent.children.count(done.name))
          return fail(error, line_of(lt), done.name + ": given twice in " + stack[1].name),
                 std::nullopt;
        parent.children[done.name] = {line_of(done.pos), done.text};
      }
      continue;
    }
    const bool self_closing = !tag.empty() && tag.back() == '/';
    if (self_closing) tag.pop_back();
    const auto name_end = tag.find_first_of(" \t\r\n");
    const std::string name = tag.substr(0, name_end);
    if (name.empty()) return fail(error, line_of(lt), "a tag without a name"), std::nullopt;
    if (stack.empty()) {
      if (root_seen || name != "opencv_storage")
        return fail(error, line_of(lt), "the root element must be <opencv_storage>"),
               std::nullopt;
      root_seen = true;
    } else if (stack.size() == 1) {
      if (doc.entries.count(name))
        return fail(error, line_of(lt),
                    name + ": given twice (first on line " +
                        std::to_string(doc.entries[name].line) + ")"),
               std::nullopt;
      Entry& entry = doc.entries[name];
      entry.line = line_of(lt);
      const std::string attributes = name_end == std::string::npos ? "" : tag.substr(name_end);
      const auto type_at = attributes.find("type_id=");
      if (type_at != std::string::npos) {
        const std::string rest = attributes.substr(type_at + 8);
        const auto e = rest.find_first_of(" \t\r\n");
        entry.type = unquote(trim(rest.substr(0, e)));
      }
    }
    if (!self_closing) stack.push_back({name, {}, lt});
    else if (stack.size() == 2) doc.entries[stack[1].name].is_block = true;
  }
  if (!stack.empty())
    return fail(error, line_of(stack.back().pos), "<" + stack.back().name + "> is never closed"),
           std::nullopt;
  if (!root_seen) return fail(error, 1, "no <opencv_storage> element"), std::nullopt;
  return doc;
}

std::optional<long long> parse_integer(const std::string& text) {
  const std::string t = trim(text);
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (b != e && *b == '+') ++b;
  long long value = 0;
  const auto [end, ec] = std::from_chars(b, e, value);
  if (ec != std::errc() || end != e || b == e) return std::nullopt;
  return value;
}

std::optional<double> number(const std::string& t) {
  std::string lower;
  for (char c : t) lower.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  if (lower == ".nan" || lower == "nan") return std::numeric_limits<double>::quiet_NaN();
  if (lower == ".inf" || lower == "+.inf" || lower == "inf") return std::numeric_limits<double>::infinity();
  if (lower == "-.inf" || lower == "-inf") return -std::numeric_limits<double>::infinity();
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (b != e && *b == '+') ++b;
  double value = 0;
  const auto [end, ec] = std::from_chars(b, e, value);
  if (ec != std::errc() || end != e || b == e) return std::nullopt;
  return value;
}

}  // namespace

std::optional<Document> parse(const std::string& with_bom, std::string* error) {
  // A UTF-8 byte order mark (editors on Windows write one) is not part of the text.
  const std::string text =
      with_bom.rfind("\xEF\xBB\xBF", 0) == 0 ? with_bom.substr(3) : with_bom;
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '<') return parse_xml(text, error);
  if (first != std::string::npos && text[first] == '{') {
    fail(error, 1, "JSON calibration files are not read; write it as YAML or XML");
    return std::nullopt;
  }
  return parse_yaml(text, error);
}

std::optional<long long> integer(const Entry& entry) {
  if (entry.is_block) return std::nullopt;
  return parse_integer(entry.scalar);
}

std::optional<Matrix> matrix(const Document& doc, const Entry& entry, int max_side,
                             std::string* error) {
  auto bad = [&](int line, const std::string& why) -> std::optional<Matrix> {
    fail(error, line, why);
    return std::nullopt;
  };
  if (!entry.is_block || (!entry.type.empty() && entry.type != "opencv-matrix"))
    return bad(entry.line, "must be an opencv-matrix (rows, cols, dt, data)");
  for (const char* field : {"rows", "cols", "data"})
    if (!entry.children.count(field))
      return bad(entry.line, std::string("must be an opencv-matrix: no ") + field);
  Matrix m;
  for (const char* field : {"rows", "cols"}) {
    const auto& child = entry.children.at(field);
    const auto value = parse_integer(child.text);
    if (!value || *value < 1 || *value > max_side)
      return bad(child.line, std::string(field) + ": must be an integer in 1.." +
                                 std::to_string(max_side));
    (field[0] == 'r' ? m.rows : m.cols) = static_cast<int>(*value);
  }
  if (entry.children.count("dt")) {
    const auto& dt = entry.children.at("dt");
    const std::string type = unquote(trim(dt.text));
    // OpenCV's element type letters, a leading count being the channels ("2f" = 2 floats).
    if (type.size() != 1 || std::string("ucwsifdh").find(type[0]) == std::string::npos)
      return bad(dt.line, "dt: \"" + type.substr(0, 20) + "\" is not a single-channel number type");
  }
  const auto& data = entry.children.at("data");
  std::string list = trim(data.text);
  std::vector<std::string> tokens;
  if (doc.xml) {
    size_t i = 0;
    while (i < list.size()) {
      const auto b = list.find_first_not_of(" \t\r\n", i);
      if (b == std::string::npos) break;
      auto e = list.find_first_of(" \t\r\n", b);
      if (e == std::string::npos) e = list.size();
      tokens.push_back(list.substr(b, e - b));
      i = e;
    }
  } else {
    if (list.size() < 2 || list.front() != '[' || list.back() != ']')
      return bad(data.line, "data: must be a list \"[ a, b, ... ]\"");
    list = trim(list.substr(1, list.size() - 2));
    if (!list.empty()) {
      size_t b = 0;
      while (true) {
        const auto e = list.find(',', b);
        tokens.push_back(trim(list.substr(b, e == std::string::npos ? std::string::npos : e - b)));
        if (e == std::string::npos) break;
        b = e + 1;
      }
    }
  }
  for (const auto& token : tokens) {
    const auto value = number(token);
    if (!value) return bad(data.line, "data: \"" + token.substr(0, 30) + "\" is not a number");
    m.data.push_back(*value);
  }
  if (m.data.size() != static_cast<size_t>(m.rows) * m.cols)
    return bad(data.line, "data: holds " + std::to_string(m.data.size()) + " numbers, rows x cols is " +
                              std::to_string(m.rows * m.cols));
  return m;
}

}  // namespace artrack::detect::calibration_text
