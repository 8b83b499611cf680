#include <suitesparse/amd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "fusemap/core/error.h"
#include "sparse_lm_system.h"

namespace fusemap {

namespace {

using System = sparse_lm::BlockSystem;

// Where the variable blocks go: their ordering, columns and the pattern of H around them.
struct Layout {
  std::vector<int> var_of;                 // block -> variable index or -1
  std::vector<std::vector<int>> adjacent;  // variable -> variables sharing a residual
  std::vector<int> order, position;        // elimination order and its inverse
  std::vector<int> first_col;              // by position: first scalar column (n at the end)
  std::vector<std::vector<std::pair<int, int>>> lower;  // by position: (lower position, offset)
  std::vector<int> lower_rows;  // by position: rows above the diagonal block
};

// The blocks that some residual uses and that are not held constant become the variables.
void SelectVariables(System& s, Layout& l) {
  const size_t nb = s.blocks.size();
  std::vector<char> used(nb, 0);
  for (const System::Residual& r : s.residuals) {
    for (const int b : r.blocks) used[static_cast<size_t>(b)] = 1;
  }
  l.var_of.assign(nb, -1);
  s.var_blocks.clear();
  for (size_t b = 0; b < nb; ++b) {
    if (used[b] && !s.blocks[b].constant) {
      l.var_of[b] = static_cast<int>(s.var_blocks.size());
      s.var_blocks.push_back(static_cast<int>(b));
    }
  }
}

// Block graph and its approximate minimum degree ordering; scalar columns in that order.
void OrderVariables(System& s, Layout& l) {
  const int nv = static_cast<int>(s.var_blocks.size());
  l.adjacent.assign(static_cast<size_t>(nv), {});
  for (const System::Residual& r : s.residuals) {
    for (const int a : r.blocks) {
      for (const int b : r.blocks) {
        if (a != b && l.var_of[a] >= 0 && l.var_of[b] >= 0) {
          l.adjacent[l.var_of[a]].push_back(l.var_of[b]);
        }
      }
    }
  }
  std::vector<int> graph_colptr(static_cast<size_t>(nv) + 1, 0), graph_rows;
  for (int v = 0; v < nv; ++v) {
    std::vector<int>& adj = l.adjacent[v];
    std::sort(adj.begin(), adj.end());
    adj.erase(std::unique(adj.begin(), adj.end()), adj.end());
    graph_rows.insert(graph_rows.end(), adj.begin(), adj.end());
    graph_colptr[v + 1] = static_cast<int>(graph_rows.size());
  }
  l.order.resize(static_cast<size_t>(nv));
  l.position.resize(static_cast<size_t>(nv));
  for (int k = 0; k < nv; ++k) l.order[k] = k;
  if (nv > 1 && amd_order(nv, graph_colptr.data(), graph_rows.data(), l.order.data(), nullptr,
                          nullptr) < AMD_OK) {
    for (int k = 0; k < nv; ++k) l.order[k] = k;  // the ordering only affects speed
  }
  for (int k = 0; k < nv; ++k) l.position[l.order[k]] = k;

  s.var_tangent_at.assign(static_cast<size_t>(nv), 0);
  l.first_col.assign(static_cast<size_t>(nv) + 1, 0);
  for (int k = 0; k < nv; ++k) {
    l.first_col[k + 1] = l.first_col[k] + s.blocks[s.var_blocks[l.order[k]]].tangent;
  }
  s.n = l.first_col[nv];
  for (int v = 0; v < nv; ++v) s.var_tangent_at[v] = l.first_col[l.position[v]];
}

// Upper-triangular pattern: the columns of the block at position k hold the rows of its
// neighbours at lower positions (ascending), then its own rows up to the diagonal.
void BuildPattern(System& s, Layout& l) {
  const int nv = static_cast<int>(s.var_blocks.size());
  const std::vector<int>& first_col = l.first_col;
  l.lower.assign(static_cast<size_t>(nv), {});
  l.lower_rows.assign(static_cast<size_t>(nv), 0);
  for (int k = 0; k < nv; ++k) {
    std::vector<std::pair<int, int>>& lk = l.lower[k];
    for (const int u : l.adjacent[l.order[k]]) {
      if (l.position[u] < k) lk.emplace_back(l.position[u], 0);
    }
    std::sort(lk.begin(), lk.end());
    int offset = 0;
    for (auto& [p, off] : lk) {
      off = offset;
      offset += first_col[p + 1] - first_col[p];
    }
    l.lower_rows[k] = offset;
  }
  s.colptr.assign(static_cast<size_t>(s.n) + 1, 0);
  for (int k = 0; k < nv; ++k) {
    const int t = first_col[k + 1] - first_col[k];
    for (int c = 0; c < t; ++c) {
      s.colptr[first_col[k] + c + 1] = s.colptr[first_col[k] + c] + l.lower_rows[k] + c + 1;
    }
  }
  s.rows.resize(static_cast<size_t>(s.colptr[s.n]));
  s.diagonal_at.resize(static_cast<size_t>(s.n));
  for (int k = 0; k < nv; ++k) {
    const int t = first_col[k + 1] - first_col[k];
    for (int c = 0; c < t; ++c) {
      int at = s.colptr[first_col[k] + c];
      for (const auto& [p, off] : l.lower[k]) {
        for (int i = first_col[p]; i < first_col[p + 1]; ++i) s.rows[at++] = i;
      }
      for (int i = 0; i <= c; ++i) s.rows[at++] = first_col[k] + i;
      s.diagonal_at[first_col[k] + c] = at - 1;
    }
  }
}

// State copies (x and the candidate) and the plus-Jacobian storage.
void CopyState(System& s) {
  const int nv = static_cast<int>(s.var_blocks.size());
  s.var_ambient_at.assign(static_cast<size_t>(nv), 0);
  s.var_plus_at.assign(static_cast<size_t>(nv), -1);
  int ambient = 0, plus = 0;
  for (int v = 0; v < nv; ++v) {
    const System::Block& b = s.blocks[s.var_blocks[v]];
    s.var_ambient_at[v] = ambient;
    ambient += b.size;
    if (b.manifold) {
      s.var_plus_at[v] = plus;
      plus += b.size * b.tangent;
    }
  }
  s.x.resize(static_cast<size_t>(ambient));
  for (int v = 0; v < nv; ++v) {
    const System::Block& b = s.blocks[s.var_blocks[v]];
    std::copy_n(b.x, b.size, s.x.data() + s.var_ambient_at[v]);
  }
  s.candidate = s.x;
  s.plus_jacobians.assign(static_cast<size_t>(plus), 0.0);
}

// Where each pair of variable slots of a residual adds its product into H.
void AddPairs(const Layout& l, System::Work& w) {
  const int slots = static_cast<int>(w.var.size());
  for (int s = 0; s < slots; ++s) {
    if (w.var[s] < 0) continue;
    for (int t = s; t < slots; ++t) {
      if (w.var[t] < 0) continue;
      int lo = s, hi = t;
      if (l.position[w.var[lo]] > l.position[w.var[hi]]) std::swap(lo, hi);
      const int k = l.position[w.var[hi]];
      System::Pair p{lo, hi, l.first_col[k], l.lower_rows[k], lo == hi};
      if (!p.diagonal) {
        const auto it = std::lower_bound(l.lower[k].begin(), l.lower[k].end(),
                                         std::make_pair(l.position[w.var[lo]], 0));
        p.offset = it->second;
      }
      w.pairs.push_back(p);
    }
  }
}

// Residual work lists: the residuals on at least one variable, and the fixed ones.
void ListWork(System& s, const Layout& l) {
  s.work.clear();
  s.fixed_residuals.clear();
  for (size_t i = 0; i < s.residuals.size(); ++i) {
    const System::Residual& r = s.residuals[i];
    System::Work w;
    w.index = static_cast<int>(i);
    w.m = r.cost->num_residuals();
    bool any = false;
    for (const int b : r.blocks) {
      const int v = l.var_of[b];
      w.var.push_back(v);
      w.at_x.push_back(v >= 0 ? s.x.data() + s.var_ambient_at[v] : s.blocks[b].x);
      w.at_candidate.push_back(v >= 0 ? s.candidate.data() + s.var_ambient_at[v] : s.blocks[b].x);
      any = any || v >= 0;
    }
    if (!any) {
      s.fixed_residuals.push_back(static_cast<int>(i));
      continue;
    }
    AddPairs(l, w);
    s.work.push_back(std::move(w));
  }
}

}  // namespace

// Variables, the block ordering, the pattern of H and where each residual's products go.
void sparse_lm::BlockSystem::Setup() {
  Layout layout;
  SelectVariables(*this, layout);
  OrderVariables(*this, layout);
  BuildPattern(*this, layout);
  CopyState(*this);
  ListWork(*this, layout);
  h.assign(rows.size(), 0.0);
  damped.assign(rows.size(), 0.0);
  g.assign(static_cast<size_t>(n), 0.0);
  delta.assign(static_cast<size_t>(n), 0.0);
}

}  // namespace fusemap
