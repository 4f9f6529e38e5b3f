"""Learned fluents (issue 5, step 6): principal components of aligned cloth masks.

The paper suggests learning fluents from the data. :class:`MaskPCA` fits a PCA to the
aligned 100x100 masks of a corpus (each shrunk to ``mask_size`` x ``mask_size`` with
area averaging, values in [0, 1]) and turns a mask into its scores on the first
``n_components`` components: fluents ``mask_pc1``, ``mask_pc2``, ... It is saved as JSON
(schema ``deductive-fold/mask-pca``, version 1) with its hyper-parameters, mean,
components and explained variance.

Each component's sign is fixed (largest-magnitude loading positive), and the PCA uses the
exact SVD, so the same masks give the same model.
"""

import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin

from ..artifacts import read_json, write_json
from ..errors import DataError, ModelError, SchemaError
from ..fluents import register_fluent

MASK_PCA_SCHEMA = "deductive-fold/mask-pca"


def mask_pca_fluent_names(n_components):
    names = []
    for i in range(1, n_components + 1):
        register_fluent(f"mask_pc{i}", "", f"score of the aligned mask on learned principal "
                        f"component {i} of a corpus of masks")
        names.append(f"mask_pc{i}")
    return names


def _as_vectors(masks, size):
    import cv2

    masks = [np.asarray(m) for m in masks]
    if not masks:
        raise DataError("no masks to fit or transform")
    out = np.empty((len(masks), size * size))
    for i, m in enumerate(masks):   # one resize per mask (not per pixel)
        if m.ndim != 2:
            raise DataError(f"mask {i} is not a 2-D image (shape {m.shape})")
        f = (m > 0).astype(np.float32)
        out[i] = cv2.resize(f, (size, size), interpolation=cv2.INTER_AREA).reshape(-1)
    return out


class MaskPCA(TransformerMixin, BaseEstimator):
    """PCA of aligned cloth masks as learned fluents (a scikit-learn transformer)."""

    def __init__(self, n_components=8, mask_size=32, random_state=0):
        self.n_components = n_components
        self.mask_size = mask_size
        self.random_state = random_state

    def fit(self, masks, y=None):
        from sklearn.decomposition import PCA

        X = _as_vectors(masks, self.mask_size)
        k = int(self.n_components)
        if not 1 <= k <= min(X.shape):
            raise ModelError(f"n_components={k} needs at least {k} masks (got {len(X)})")
        pca = PCA(n_components=k, svd_solver="full", random_state=self.random_state).fit(X)
        comps = pca.components_.copy()
        signs = np.sign(comps[np.arange(k), np.argmax(np.abs(comps), axis=1)])
        comps *= np.where(signs == 0, 1.0, signs)[:, None]
        self.mean_ = pca.mean_
        self.components_ = comps
        self.explained_variance_ = pca.explained_variance_
        self.explained_variance_ratio_ = pca.explained_variance_ratio_
        self.n_samples_seen_ = len(X)
        self.n_features_in_ = X.shape[1]
        return self

    def _check_fitted(self):
        if not hasattr(self, "components_"):
            raise ModelError("MaskPCA is not fitted; call fit(masks) or MaskPCA.load(path)")

    def transform(self, masks):
        self._check_fitted()
        X = _as_vectors(masks, self.mask_size)
        return (X - self.mean_) @ self.components_.T

    def inverse_transform(self, scores):
        self._check_fitted()
        X = np.asarray(scores, float) @ self.components_ + self.mean_
        return X.reshape(-1, self.mask_size, self.mask_size)

    def get_feature_names_out(self, input_features=None):
        self._check_fitted()
        return np.array(mask_pca_fluent_names(len(self.components_)), dtype=object)

    def append_scores(self, table, masks):
        """``table`` with the scores of ``masks`` (one per row, in row order, as
        ``extract_table`` returns them) appended as fluents ``mask_pc1``, ..."""
        from ..table import FluentTable

        if len(masks) != len(table):
            raise DataError(f"{len(masks)} masks for a table of {len(table)} rows")
        clash = [n for n in self.get_feature_names_out() if n in table.fluent_names]
        if clash:
            raise DataError(f"the table already has the fluents {clash}", table.source)
        scores = self.transform(masks)
        return FluentTable(np.hstack([table.values, scores]), table.videos, table.frames,
                           list(table.fluent_names) + list(self.get_feature_names_out()))

    # -- artifact ----------------------------------------------------------------------
    def save(self, path):
        self._check_fitted()
        return write_json(path, {
            "params": self.get_params(),
            "n_samples_seen": int(self.n_samples_seen_),
            "fluent_names": list(self.get_feature_names_out()),
            "explained_variance": self.explained_variance_.tolist(),
            "explained_variance_ratio": self.explained_variance_ratio_.tolist(),
            "mean": self.mean_.tolist(),
            "components": self.components_.tolist(),
        }, MASK_PCA_SCHEMA, 1)

    @classmethod
    def load(cls, path):
        doc = read_json(path, MASK_PCA_SCHEMA, (1,))
        try:
            model = cls(**doc["params"])
            mean = np.asarray(doc["mean"], float)
            comps = np.asarray(doc["components"], float)
            ev = np.asarray(doc["explained_variance"], float)
            evr = np.asarray(doc["explained_variance_ratio"], float)
            n_seen = int(doc["n_samples_seen"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SchemaError(f"malformed mask PCA ({type(exc).__name__}: {exc})", path) \
                from None
        d = model.mask_size ** 2
        if mean.shape != (d,) or comps.ndim != 2 or comps.shape[1] != d \
                or comps.shape[0] != model.n_components or ev.shape != (comps.shape[0],):
            raise SchemaError(f"mask PCA arrays do not fit mask_size={model.mask_size} and "
                              f"n_components={model.n_components}", path)
        model.mean_, model.components_ = mean, comps
        model.explained_variance_, model.explained_variance_ratio_ = ev, evr
        model.n_samples_seen_, model.n_features_in_ = n_seen, d
        return model
