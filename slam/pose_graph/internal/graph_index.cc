#include "slam/pose_graph/internal/graph_index.h"

#include <numeric>

namespace rfs::slam::internal {
namespace {

size_t Find(std::vector<size_t>& parent, size_t v) {
  while (parent[v] != v) {
    parent[v] = parent[parent[v]];
    v = parent[v];
  }
  return v;
}

}  // namespace

size_t GraphIndex::PriorNode(const PoseGraph2d& graph, size_t k) const {
  const PoseGraphPrior& p = graph.priors[k];
  return p.node_a != p.node_b && p.fraction > 0.5 ? prior_b[k] : prior_a[k];
}

Rigid2d GraphIndex::PriorNodeMeasurement(const PoseGraph2d& graph,
                                         size_t k) const {
  const PoseGraphPrior& p = graph.priors[k];
  const bool on_b = PriorNode(graph, k) == prior_b[k] && p.node_a != p.node_b;
  return p.world_T_observation *
         (on_b ? p.b_T_observation : p.a_T_observation).inverse();
}

GraphIndex BuildGraphIndex(const PoseGraph2d& graph) {
  GraphIndex g;
  const size_t n = graph.nodes.size();
  g.index.reserve(n);
  for (size_t i = 0; i < n; ++i) g.index[graph.nodes[i].id] = i;
  for (const PoseGraphEdge& e : graph.edges) {
    g.edge_from.push_back(g.index.at(e.from));
    g.edge_to.push_back(g.index.at(e.to));
  }
  for (const PoseGraphPrior& p : graph.priors) {
    g.prior_a.push_back(g.index.at(p.node_a));
    g.prior_b.push_back(g.index.at(p.node_b));
  }

  // Connected components (edges and two-node priors join nodes); a component
  // is anchored by a fixed node or any prior.
  std::vector<size_t> parent(n);
  std::iota(parent.begin(), parent.end(), size_t{0});
  auto join = [&](size_t a, size_t b) {
    parent[Find(parent, a)] = Find(parent, b);
  };
  for (size_t k = 0; k < g.edge_from.size(); ++k) {
    join(g.edge_from[k], g.edge_to[k]);
  }
  for (size_t k = 0; k < g.prior_a.size(); ++k)
    join(g.prior_a[k], g.prior_b[k]);
  std::vector<bool> anchored(n, false);
  for (size_t i = 0; i < n; ++i) {
    if (graph.nodes[i].fixed) anchored[Find(parent, i)] = true;
  }
  for (size_t k = 0; k < g.prior_a.size(); ++k) {
    anchored[Find(parent, g.prior_a[k])] = true;
  }
  g.held.assign(n, false);
  for (size_t i = 0; i < n; ++i) {
    const size_t root = Find(parent, i);
    if (graph.nodes[i].fixed) {
      g.held[i] = true;
    } else if (!anchored[root]) {
      // The first node of an unanchored component holds its gauge.
      g.held[i] = true;
      anchored[root] = true;
    }
  }
  return g;
}

}  // namespace rfs::slam::internal
