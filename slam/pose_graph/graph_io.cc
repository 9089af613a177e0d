#include "slam/pose_graph/graph_io.h"

#include <array>
#include <charconv>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

namespace rfs::slam {
namespace {

// Splits a line at blanks and tabs.
std::vector<std::string_view> Fields(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

class LineParser {
 public:
  LineParser(std::string_view name, int64_t line) : name_(name), line_(line) {}

  std::string Where() const {
    return std::string(name_) + ":" + std::to_string(line_);
  }
  Status Error(const std::string& what) const {
    return InvalidArgumentError(what, Where());
  }

  StatusOr<double> Number(std::string_view field, const char* what) const {
    double value = 0;
    const char* end = field.data() + field.size();
    // from_chars rejects a leading '+'; files written by other tools carry
    // none, but accept it for hand-written graphs.
    const char* begin = field.data();
    if (begin != end && *begin == '+') ++begin;
    const auto [ptr, ec] = std::from_chars(begin, end, value);
    if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
      return Error(std::string(what) + " '" + std::string(field) +
                   "' is not a finite number");
    }
    return value;
  }

  StatusOr<int64_t> Id(std::string_view field, const char* what) const {
    int64_t value = 0;
    const auto [ptr, ec] =
        std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || ptr != field.data() + field.size()) {
      return Error(std::string(what) + " '" + std::string(field) +
                   "' is not an integer id");
    }
    return value;
  }

 private:
  std::string_view name_;
  int64_t line_;
};

// Upper triangle (row-major) into a symmetric matrix.
Eigen::Matrix3d FromUpperTriangle(const std::array<double, 6>& u) {
  Eigen::Matrix3d m;
  m << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
  return m;
}

struct Builder {
  PoseGraph2d graph;
  std::unordered_map<int64_t, size_t> index;
  std::vector<int64_t> fixed;

  // Returns false when the vertex existed with a pose.
  bool AddVertex(int64_t id, const Rigid2d& pose) {
    auto [it, inserted] = index.emplace(id, graph.nodes.size());
    if (inserted) {
      graph.nodes.push_back({id, pose, false, true});
      return true;
    }
    PoseGraphNode& node = graph.nodes[it->second];
    if (node.has_guess) return false;
    node.world_T_node = pose;
    node.has_guess = true;
    return true;
  }
  void Reference(int64_t id) {
    if (index.emplace(id, graph.nodes.size()).second) {
      graph.nodes.push_back({id, Rigid2d(), false, false});
    }
  }
};

enum class Dialect { kG2o, kToro };

StatusOr<PoseGraph2d> Parse(std::string_view text,
                            std::string_view name,
                            Dialect dialect) {
  Builder b;
  int64_t line_number = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::vector<std::string_view> f = Fields(line);
    if (f.empty() || f[0].front() == '#') continue;
    const LineParser p(name, line_number);
    const std::string_view tag = f[0];

    auto expect = [&](size_t count) -> Status {
      if (f.size() != count) {
        return p.Error(std::string(tag) + " needs " +
                       std::to_string(count - 1) + " fields, found " +
                       std::to_string(f.size() - 1));
      }
      return Status::Ok();
    };
    auto pose_at = [&](size_t i) -> StatusOr<Rigid2d> {
      RFS_ASSIGN_OR_RETURN(const double x, p.Number(f[i], "x"));
      RFS_ASSIGN_OR_RETURN(const double y, p.Number(f[i + 1], "y"));
      RFS_ASSIGN_OR_RETURN(const double t, p.Number(f[i + 2], "theta"));
      return Rigid2d(x, y, t);
    };
    auto information_at = [&](size_t i) -> StatusOr<Eigen::Matrix3d> {
      std::array<double, 6> v{};
      for (size_t k = 0; k < 6; ++k) {
        RFS_ASSIGN_OR_RETURN(v[k], p.Number(f[i + k], "information entry"));
      }
      if (dialect == Dialect::kG2o) return FromUpperTriangle(v);
      // TORO: xx xy yy tt xt yt.
      return FromUpperTriangle({v[0], v[1], v[4], v[2], v[5], v[3]});
    };
    auto check_information = [&](const Eigen::Matrix3d& info) -> Status {
      const Status s = ValidateInformationMatrix(info, "");
      if (!s.ok()) return p.Error(s.message());
      return Status::Ok();
    };

    const bool vertex = dialect == Dialect::kG2o
                            ? tag == "VERTEX_SE2"
                            : (tag == "VERTEX2" || tag == "VERTEX");
    const bool edge = dialect == Dialect::kG2o
                          ? tag == "EDGE_SE2"
                          : (tag == "EDGE2" || tag == "EDGE");
    if (vertex) {
      RFS_RETURN_IF_ERROR(expect(5));
      RFS_ASSIGN_OR_RETURN(const int64_t id, p.Id(f[1], "vertex id"));
      RFS_ASSIGN_OR_RETURN(const Rigid2d pose, pose_at(2));
      if (!b.AddVertex(id, pose)) {
        return p.Error("vertex " + std::to_string(id) + " given twice");
      }
    } else if (edge) {
      RFS_RETURN_IF_ERROR(expect(12));
      RFS_ASSIGN_OR_RETURN(const int64_t from, p.Id(f[1], "edge from-id"));
      RFS_ASSIGN_OR_RETURN(const int64_t to, p.Id(f[2], "edge to-id"));
      if (from == to) {
        return p.Error("edge from " + std::to_string(from) + " to itself");
      }
      RFS_ASSIGN_OR_RETURN(const Rigid2d measurement, pose_at(3));
      RFS_ASSIGN_OR_RETURN(const Eigen::Matrix3d info, information_at(6));
      RFS_RETURN_IF_ERROR(check_information(info));
      b.Reference(from);
      b.Reference(to);
      b.graph.edges.push_back({from, to, measurement, info});
    } else if (dialect == Dialect::kG2o && tag == "FIX") {
      if (f.size() < 2) return p.Error("FIX needs at least one id");
      for (size_t i = 1; i < f.size(); ++i) {
        RFS_ASSIGN_OR_RETURN(const int64_t id, p.Id(f[i], "fixed id"));
        b.fixed.push_back(id);
      }
    } else if (dialect == Dialect::kG2o && tag == "EDGE_PRIOR_SE2") {
      RFS_RETURN_IF_ERROR(expect(11));
      RFS_ASSIGN_OR_RETURN(const int64_t id, p.Id(f[1], "prior node id"));
      RFS_ASSIGN_OR_RETURN(const Rigid2d measurement, pose_at(2));
      RFS_ASSIGN_OR_RETURN(const Eigen::Matrix3d info, information_at(5));
      RFS_RETURN_IF_ERROR(check_information(info));
      b.Reference(id);
      PoseGraphPrior prior;
      prior.node_a = prior.node_b = id;
      prior.world_T_observation = measurement;
      prior.information = info;
      prior.label = p.Where();
      b.graph.priors.push_back(prior);
    } else {
      return p.Error(
          "unsupported record '" + std::string(tag) +
          (dialect == Dialect::kG2o
               ? "' (a 2D pose graph has VERTEX_SE2, EDGE_SE2, FIX and "
                 "EDGE_PRIOR_SE2 records)"
               : "' (a TORO 2D graph has VERTEX2 and EDGE2 records)"));
    }
  }
  for (const int64_t id : b.fixed) {
    const auto it = b.index.find(id);
    if (it == b.index.end()) {
      return InvalidArgumentError(
          "FIX names vertex " + std::to_string(id) + " that does not exist",
          std::string(name));
    }
    b.graph.nodes[it->second].fixed = true;
  }
  const Status valid = ValidatePoseGraph(b.graph);
  if (!valid.ok()) return valid.WithContext(name);
  return std::move(b.graph);
}

// The shortest decimal that reads back to the same double.
void AppendNumber(std::string& out, double v) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, ec == std::errc() ? ptr : buf);
}

void AppendPose(std::string& out, const Rigid2d& p) {
  out += ' ';
  AppendNumber(out, p.x());
  out += ' ';
  AppendNumber(out, p.y());
  out += ' ';
  AppendNumber(out, p.theta());
}

void AppendInformation(std::string& out,
                       const Eigen::Matrix3d& m,
                       PoseGraphFormat format) {
  const std::array<double, 6> v =
      format == PoseGraphFormat::kG2o
          ? std::array<double, 6>{m(0, 0),
                                  m(0, 1),
                                  m(0, 2),
                                  m(1, 1),
                                  m(1, 2),
                                  m(2, 2)}
          : std::array<double, 6>{
                m(0, 0), m(0, 1), m(1, 1), m(2, 2), m(0, 2), m(1, 2)};
  for (const double x : v) {
    out += ' ';
    AppendNumber(out, x);
  }
}

}  // namespace

StatusOr<PoseGraphFormat> ParsePoseGraphFormat(std::string_view text) {
  if (text == "g2o") return PoseGraphFormat::kG2o;
  if (text == "toro") return PoseGraphFormat::kToro;
  return InvalidArgumentError("unknown pose graph format '" +
                              std::string(text) + "' (expected g2o or toro)");
}

std::string_view PoseGraphFormatName(PoseGraphFormat format) {
  return format == PoseGraphFormat::kG2o ? "g2o" : "toro";
}

PoseGraphFormat DetectPoseGraphFormat(std::string_view text) {
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::vector<std::string_view> f = Fields(text.substr(pos, eol - pos));
    pos = eol + 1;
    if (f.empty() || f[0].front() == '#') continue;
    const std::string_view tag = f[0];
    if (tag == "VERTEX2" || tag == "EDGE2" || tag == "VERTEX" ||
        tag == "EDGE") {
      return PoseGraphFormat::kToro;
    }
    return PoseGraphFormat::kG2o;
  }
  return PoseGraphFormat::kG2o;
}

StatusOr<PoseGraph2d> ParseG2o(std::string_view text, std::string_view name) {
  return Parse(text, name, Dialect::kG2o);
}

StatusOr<PoseGraph2d> ParseToro(std::string_view text, std::string_view name) {
  return Parse(text, name, Dialect::kToro);
}

StatusOr<PoseGraph2d> ParsePoseGraph(std::string_view text,
                                     std::string_view name) {
  return DetectPoseGraphFormat(text) == PoseGraphFormat::kToro
             ? ParseToro(text, name)
             : ParseG2o(text, name);
}

StatusOr<std::string> FormatPoseGraph(const PoseGraph2d& graph,
                                      PoseGraphFormat format) {
  RFS_RETURN_IF_ERROR(ValidatePoseGraph(graph));
  if (format == PoseGraphFormat::kToro && !graph.priors.empty()) {
    return InvalidArgumentError(
        "the TORO format has no record for the graph's " +
        std::to_string(graph.priors.size()) +
        " absolute priors; write g2o instead");
  }
  const bool g2o = format == PoseGraphFormat::kG2o;
  std::string out;
  out.reserve(graph.nodes.size() * 48 + graph.edges.size() * 128);
  for (const PoseGraphNode& n : graph.nodes) {
    out += g2o ? "VERTEX_SE2 " : "VERTEX2 ";
    out += std::to_string(n.id);
    AppendPose(out, n.world_T_node);
    out += '\n';
  }
  if (g2o) {
    for (const PoseGraphNode& n : graph.nodes) {
      if (n.fixed) out += "FIX " + std::to_string(n.id) + "\n";
    }
  }
  for (const PoseGraphEdge& e : graph.edges) {
    out += g2o ? "EDGE_SE2 " : "EDGE2 ";
    out += std::to_string(e.from) + " " + std::to_string(e.to);
    AppendPose(out, e.from_T_to);
    AppendInformation(out, e.information, format);
    out += '\n';
  }
  for (const PoseGraphPrior& p : graph.priors) {
    const bool on_b = p.node_a != p.node_b && p.fraction > 0.5;
    const Rigid2d& offset = on_b ? p.b_T_observation : p.a_T_observation;
    out += "EDGE_PRIOR_SE2 " + std::to_string(on_b ? p.node_b : p.node_a);
    AppendPose(out, p.world_T_observation * offset.inverse());
    AppendInformation(out, p.information, format);
    out += '\n';
  }
  return out;
}

}  // namespace rfs::slam
