/* test_helpers.c - the component files' shared numeric helpers
 * (eha_component.h): eha_tanh against libm's tanh, and the valve law's
 * flow-only path against the path that also returns its derivatives. */
#include "eha/eha_component.h"

#include <math.h>

#include "eha_check.h"

static void test_tanh(void)
{
    double worst = 0.0;
    int i, odd = 1, bounded = 1;
    for (i = -400000; i <= 400000; ++i) {
        double x = i * 1e-4, d = fabs(eha_tanh(x) - tanh(x)); /* -40 .. 40 */
        if (d > worst) worst = d;
        if (eha_tanh(-x) != -eha_tanh(x)) odd = 0;
        if (fabs(eha_tanh(x)) > 1.0) bounded = 0;
    }
    for (i = 1; i <= 1000; ++i) { /* small arguments: absolute, not relative, accuracy */
        double x = i * 1e-12, d = fabs(eha_tanh(x) - tanh(x));
        if (d > worst) worst = d;
    }
    CHECKF(worst < 3e-16, "|eha_tanh - tanh| <= %.3g", worst);
    CHECK(odd);
    CHECK(bounded);
    CHECK(eha_tanh(0.0) == 0.0);
    CHECK(eha_tanh(1e300) == 1.0 && eha_tanh(-1e300) == -1.0);
    CHECK(eha_tanh(INFINITY) == 1.0 && eha_tanh(-INFINITY) == -1.0);
    CHECK(isnan(eha_tanh(NAN)));
}

/* the rhs's flow-only call and the Jacobian's call give the same flow, shut,
 * in the band and open, laminar and turbulent */
static void test_valve_law_paths(void)
{
    const double laws[2][3] = {{0.0, 1.5e5, 3e4}, {1.0, 1.5e5, 3e4}};
    const double lams[] = {0.0, 1e-9, 0.3, 1.0};
    const double dps[] = {-2e7, -1.5e5, -3e4, -1.0, 0.0, 2.0, 3e4, 1.5e5, 3e6, 2e7};
    double g = 1.6e-9, gl = 1e-14, worst = 0.0, ddp, dlam;
    int a, b, c;
    for (a = 0; a < 2; ++a)
        for (b = 0; b < 4; ++b)
            for (c = 0; c < 10; ++c) {
                double f1 = eha_valve_law(laws[a], g, gl, lams[b], dps[c], NULL, NULL);
                double f2 = eha_valve_law(laws[a], g, gl, lams[b], dps[c], &ddp, &dlam);
                double r = fabs(f1 - f2) / (fabs(f2) + 1e-300);
                if (f1 != f2 && r > worst) worst = r;
            }
    CHECKF(worst < 4e-16, "flow-only and full paths differ by %.3g (relative)", worst);
    /* the turbulent law passes the laminar flow at the rated drop (docs/model.md [M5c]) */
    {
        double f = eha_valve_law(laws[1], g, 0.0, 1.0, 1.5e5, NULL, NULL);
        CHECKF(fabs(f / (g * 1.5e5) - 1.0) < 0.03, "turbulent flow at the rated drop %.4g of G dp_r", f / (g * 1.5e5));
    }
}

int main(void)
{
    test_tanh();
    test_valve_law_paths();
    return check_report();
}
