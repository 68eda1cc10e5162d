"""Human-factors statistics of chapter 4: covariance, Pearson and Spearman tests, factor groups, factorised joint distribution, PCA with varimax rotation; CLI and offline node."""
