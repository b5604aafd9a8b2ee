// Low-variance (systematic) resampling: one random offset, n equally spaced pointers through the
// cumulative weights; a sample of weight w is copied about n * w times, with the least added variance.
#include "cmdash/localization.h"

namespace cmdash {

void resample_low_variance(SampleSet* s, SampleSet* scratch, Rng* rng) {
  const int n = s->n;
  if (n <= 0 || scratch->n != n) return;
  double total = 0;
  for (int i = 0; i < n; ++i) total += s->w[i];
  if (!(total > 0)) return;  // no information: keep the set as it is
  const double step = total / n;
  double pointer = rng->uniform() * step;
  double cum = s->w[0];
  int j = 0;
  for (int i = 0; i < n; ++i) {
    while (pointer > cum && j < n - 1) cum += s->w[++j];
    scratch->x[i] = s->x[j];
    scratch->y[i] = s->y[j];
    scratch->theta[i] = s->theta[j];
    scratch->cos_t[i] = s->cos_t[j];
    scratch->sin_t[i] = s->sin_t[j];
    scratch->w[i] = 1.0 / n;
    scratch->stuck[i] = s->stuck[j];
    pointer += step;
  }
  s->x.swap(scratch->x);
  s->y.swap(scratch->y);
  s->theta.swap(scratch->theta);
  s->cos_t.swap(scratch->cos_t);
  s->sin_t.swap(scratch->sin_t);
  s->w.swap(scratch->w);
  s->stuck.swap(scratch->stuck);
}

}  // namespace cmdash
