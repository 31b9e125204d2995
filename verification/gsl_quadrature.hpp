#pragma once
// Shared GSL plumbing for verification programs: a trampoline from C++ callables to
// gsl_function, owning handles for GSL integration workspaces and root solvers, two adaptive
// quadratures that report value, error estimate and GSL status instead of aborting (callers
// switch the GSL error handler off and count non-GSL_SUCCESS statuses), and Quadratures, which
// does both for programs with nested quadratures.

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_roots.h>

#include <memory>

namespace verification {

/// gsl_function callback evaluating the callable of type F that `params` points to at x;
/// used as `gsl_function{&gsl_trampoline<F>, &f}` for GSL quadrature and root solvers.
template <class F>
double gsl_trampoline(double x, void* params) {
  return (*static_cast<F*>(params))(x);
}

/// Deleter releasing a workspace from gsl_integration_workspace_alloc with
/// gsl_integration_workspace_free.
struct WorkspaceFree {
  void operator()(gsl_integration_workspace* w) const { gsl_integration_workspace_free(w); }
};
/// Owning handle for a GSL integration workspace; its `limit` (the size passed to
/// gsl_integration_workspace_alloc) is the subinterval limit the quadratures below use.
using Workspace = std::unique_ptr<gsl_integration_workspace, WorkspaceFree>;

/// Deleter releasing a bracketing root solver from gsl_root_fsolver_alloc with
/// gsl_root_fsolver_free.
struct SolverFree {
  void operator()(gsl_root_fsolver* s) const { gsl_root_fsolver_free(s); }
};
/// Owning handle for a GSL bracketing root solver (gsl_root_fsolver, e.g. Brent's method).
using Solver = std::unique_ptr<gsl_root_fsolver, SolverFree>;

/// Result of one GSL quadrature: the estimate, GSL's absolute error estimate, and the GSL
/// status (GSL_SUCCESS when the requested accuracy was met).
struct Quadrature {
  double value;
  double abserr;
  int status;
};

/// Int_a^inf f(x) dx by gsl_integration_qagiu: the map x = a + (1 - t)/t onto t in (0, 1],
/// integrated by QAGS (adaptive bisection with the 15-point Gauss-Kronrod rule and Wynn
/// epsilon-algorithm extrapolation), to max(epsabs, epsrel |I|) with up to w->limit
/// subintervals.
template <class F>
Quadrature integrate_to_infinity(F& f, double a, double epsabs, double epsrel,
                                 gsl_integration_workspace* w) {
  gsl_function fn{&gsl_trampoline<F>, &f};
  Quadrature q{0.0, 0.0, 0};
  q.status = gsl_integration_qagiu(&fn, a, epsabs, epsrel, w->limit, w, &q.value, &q.abserr);
  return q;
}

/// Int_a^b f(x) dx by gsl_integration_qag with GSL_INTEG_GAUSS61 (globally adaptive
/// bisection with the 61-point Gauss-Kronrod rule, no extrapolation), to
/// max(epsabs, epsrel |I|) with up to w->limit subintervals.
template <class F>
Quadrature integrate_interval(F& f, double a, double b, double epsabs, double epsrel,
                              gsl_integration_workspace* w) {
  gsl_function fn{&gsl_trampoline<F>, &f};
  Quadrature q{0.0, 0.0, 0};
  q.status = gsl_integration_qag(&fn, a, b, epsabs, epsrel, w->limit, GSL_INTEG_GAUSS61, w,
                                 &q.value, &q.abserr);
  return q;
}

/// The GSL side of a program's nested quadratures: GSL's error handler switched off (statuses
/// are counted instead of aborting; construct it before any GSL call), an outer and an inner
/// workspace of 2000 subintervals, and the count of quadratures that missed their requested
/// accuracy.
struct Quadratures {
  Quadratures() { gsl_set_error_handler_off(); }

  /// q's value, q counted as failed unless its status is GSL_SUCCESS.
  double value(const Quadrature& q) {
    if (q.status != GSL_SUCCESS) ++failed;
    return q.value;
  }

  Workspace outer{gsl_integration_workspace_alloc(2000)};
  Workspace inner{gsl_integration_workspace_alloc(2000)};
  int failed = 0;
};

}  // namespace verification
