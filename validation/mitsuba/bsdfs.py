"""Reflectance models of docs/conventions.md §3 that Mitsuba 3 has no plugin for, as Python BSDFs.

Import this module only after ``mi.set_variant()``: the classes derive from the variant's
``mi.BSDF``. ``register()`` makes them loadable as ``{"type": "lommel_seeliger", ...}``,
``{"type": "mcewen", ...}`` and ``{"type": "hapke", ...}``.

Mitsuba's BSDF interface, as these models use it (in the local shading frame, z = normal):
``si.wi`` points toward the viewer (so its cosine is μ), ``wo`` toward the light (cosine μ0);
``eval`` returns f_r·cos θ_o, ``sample`` returns the sampled ``wo`` and the weight
f_r·cos θ_o / pdf. The models are one-sided (zero below the surface on either side), like the
built-in ``diffuse``. Directions are sampled from the cosine-weighted hemisphere.

Hapke is written here from its formulas (renderer/src/brdf/hapke.rs documents them), not
translated from the renderer's code: f_r = r/μ0 with Hapke's (2012) r, IMSA with the Hapke (2002)
H-function, two-term Henyey–Greenstein, shadow-hiding and coherent-backscatter opposition effects,
Hapke's (1984) macroscopic roughness and the porosity factor K.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi


class _OneSidedDiffuse(mi.BSDF):
    """Shared machinery: cosine-weighted sampling and the validity mask; ``_fr`` is the model."""

    def __init__(self, props: mi.Properties) -> None:
        super().__init__(props)
        self._read(props)
        flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
        self.m_flags = flags
        self.m_components = [flags]

    def _read(self, props: mi.Properties) -> None:
        if not props.has_property("albedo"):
            raise ValueError(f"{type(self).__name__}: 'albedo' is required")
        self.albedo = float(props["albedo"])
        if not 0.0 <= self.albedo <= 1.0:
            raise ValueError(f"{type(self).__name__}: albedo must be in [0, 1], got {self.albedo}")

    def _fr(self, mu0, mu, cos_alpha, wi, wo):
        """f_r with μ0 = cos θ toward the light (wo), μ toward the viewer (wi), local frame."""
        raise NotImplementedError

    def _value(self, si, wo, active):
        mu = mi.Frame3f.cos_theta(si.wi)
        mu0 = mi.Frame3f.cos_theta(wo)
        valid = active & (mu > 0.0) & (mu0 > 0.0)
        # Local phase angle: between the directions toward the light and toward the viewer.
        cos_alpha = dr.clip(dr.dot(si.wi, wo), -1.0, 1.0)
        fr = self._fr(mu0, mu, cos_alpha, si.wi, wo)
        return dr.select(valid, fr * mu0, 0.0), valid, mu0

    def sample(self, ctx, si, sample1, sample2, active=True):
        wo = mi.warp.square_to_cosine_hemisphere(sample2)
        pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
        enabled = ctx.is_enabled(mi.BSDFFlags.DiffuseReflection)
        value, valid, _ = self._value(si, wo, active & enabled)
        bs = dr.zeros(mi.BSDFSample3f)
        bs.wo = wo
        bs.pdf = dr.select(valid, pdf, 0.0)
        bs.eta = 1.0
        bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
        bs.sampled_component = mi.UInt32(0)
        weight = dr.select(valid & (pdf > 0.0), value / pdf, 0.0)
        return bs, mi.Spectrum(weight)

    def eval(self, ctx, si, wo, active=True):
        if not ctx.is_enabled(mi.BSDFFlags.DiffuseReflection):
            return mi.Spectrum(0.0)
        value, _, _ = self._value(si, wo, active)
        return mi.Spectrum(value)

    def pdf(self, ctx, si, wo, active=True):
        if not ctx.is_enabled(mi.BSDFFlags.DiffuseReflection):
            return mi.Float(0.0)
        _, valid, _ = self._value(si, wo, active)
        return dr.select(valid, mi.warp.square_to_cosine_hemisphere_pdf(wo), 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        if not ctx.is_enabled(mi.BSDFFlags.DiffuseReflection):
            return mi.Spectrum(0.0), mi.Float(0.0)
        value, valid, _ = self._value(si, wo, active)
        pdf = dr.select(valid, mi.warp.square_to_cosine_hemisphere_pdf(wo), 0.0)
        return mi.Spectrum(value), pdf

    def traverse(self, callback):
        pass

    def parameters_changed(self, keys):
        pass


class LommelSeeliger(_OneSidedDiffuse):
    """Lommel-Seeliger: f_r = ϖ / (4π (μ0 + μ)), ϖ the single-scattering albedo."""

    def _fr(self, mu0, mu, cos_alpha, wi, wo):
        return self.albedo / (4.0 * math.pi * dr.maximum(mu0 + mu, 1e-12))

    def to_string(self):
        return f"LommelSeeliger[albedo={self.albedo}]"


class McEwen(_OneSidedDiffuse):
    """Lunar-Lambert (GIANT's form): f_r = (ρ/π)·[(1−β) + 2β/(μ0+μ)], β = exp(−α/60°)."""

    def _fr(self, mu0, mu, cos_alpha, wi, wo):
        alpha_deg = dr.acos(cos_alpha) * (180.0 / math.pi)
        beta = dr.exp(-alpha_deg / 60.0)
        return (self.albedo / math.pi) * ((1.0 - beta) + 2.0 * beta / dr.maximum(mu0 + mu, 1e-12))

    def to_string(self):
        return f"McEwen[albedo={self.albedo}]"


class Hapke(_OneSidedDiffuse):
    """Hapke (2012) as docs/conventions.md §3's f_r = r/μ0.

    Properties (all floats; the renderer's resolved brdf table, see render.py): w, b, c,
    bs0, hs (shadow-hiding amplitude, width), bc0, hc (coherent backscatter), theta_bar_deg, k.
    """

    KEYS = ("w", "b", "c", "bs0", "hs", "bc0", "hc", "theta_bar_deg", "k")

    def _read(self, props: mi.Properties) -> None:
        missing = [k for k in self.KEYS if not props.has_property(k)]
        if missing:
            raise ValueError(f"Hapke: missing properties {missing}")
        for k in self.KEYS:
            setattr(self, k, float(props[k]))
        if not (0.0 <= self.w <= 1.0 and 0.0 <= self.b < 1.0 and -1.0 <= self.c <= 1.0 and self.k >= 1.0):
            raise ValueError(f"Hapke: parameters out of range: {self.to_string()}")
        if (self.bs0 > 0.0 and self.hs <= 0.0) or (self.bc0 > 0.0 and self.hc <= 0.0):
            raise ValueError(f"Hapke: an opposition effect needs a width > 0: {self.to_string()}")
        gamma = math.sqrt(max(0.0, 1.0 - self.w))
        self.r0 = (1.0 - gamma) / (1.0 + gamma)
        t = math.radians(self.theta_bar_deg)
        self.rough = t > 0.0
        if self.rough:
            self.tan_t = math.tan(t)
            self.cot_t = 1.0 / self.tan_t
            self.chi = 1.0 / math.sqrt(1.0 + math.pi * self.tan_t**2)

    def _h(self, x):
        """Hapke (2002) H-function for isotropic scatterers, x > 0."""
        x = dr.maximum(x, 1e-12)
        r0 = self.r0
        return 1.0 / (1.0 - self.w * x * (r0 + 0.5 * (1.0 - 2.0 * r0 * x) * dr.log((1.0 + x) / x)))

    def _p(self, cos_g):
        """Two-term Henyey–Greenstein: (1+c)/2 back lobe, (1−c)/2 forward lobe, width b."""
        b, c = self.b, self.c
        if b == 0.0:
            return 1.0
        one = 1.0 - b * b
        back = one / dr.power(1.0 - 2.0 * b * cos_g + b * b, 1.5)
        fwd = one / dr.power(1.0 + 2.0 * b * cos_g + b * b, 1.5)
        return 0.5 * (1.0 + c) * back + 0.5 * (1.0 - c) * fwd

    def _shadowing(self, mu0, mu, cos_psi):
        """Hapke (1984): μ0e, μe and S/μ0 (S carries a factor μ0)."""
        chi, tan_t, cot_t = self.chi, self.tan_t, self.cot_t
        sin_i = dr.safe_sqrt(1.0 - mu0 * mu0)
        sin_e = dr.safe_sqrt(1.0 - mu * mu)
        big = 1e15
        cot_i = dr.select(sin_i > 0.0, mu0 / dr.maximum(sin_i, 1e-30), big)
        cot_e = dr.select(sin_e > 0.0, mu / dr.maximum(sin_e, 1e-30), big)
        e1 = lambda ct: dr.exp(-(2.0 / math.pi) * cot_t * ct)  # noqa: E731
        e2 = lambda ct: dr.exp(-(1.0 / math.pi) * dr.minimum(cot_t * cot_t * ct * ct, 1e30))  # noqa: E731
        e1i, e2i, e1e, e2e = e1(cot_i), e2(cot_i), e1(cot_e), e2(cot_e)
        psi = dr.acos(dr.clip(cos_psi, -1.0, 1.0))
        s2 = 0.5 * (1.0 - cos_psi)
        tan_half_psi = dr.safe_sqrt((1.0 - cos_psi) / dr.maximum(1.0 + cos_psi, 1e-30))
        f = dr.select(1.0 + cos_psi > 1e-7, dr.exp(-2.0 * tan_half_psi), 0.0)
        eta_i = chi * (mu0 + sin_i * tan_t * e2i / (2.0 - e1i))
        eta_e = chi * (mu + sin_e * tan_t * e2e / (2.0 - e1e))
        i_le_e = mu0 >= mu
        # i <= e
        d1 = 2.0 - e1e - psi / math.pi * e1i
        mu0e_1 = chi * (mu0 + sin_i * tan_t * (cos_psi * e2e + s2 * e2i) / d1)
        mue_1 = chi * (mu + sin_e * tan_t * (e2e - s2 * e2i) / d1)
        # e < i
        d2 = 2.0 - e1i - psi / math.pi * e1e
        mu0e_2 = chi * (mu0 + sin_i * tan_t * (e2i - s2 * e2e) / d2)
        mue_2 = chi * (mu + sin_e * tan_t * (cos_psi * e2i + s2 * e2e) / d2)
        mu0e = dr.select(i_le_e, mu0e_1, mu0e_2)
        mue = dr.select(i_le_e, mue_1, mue_2)
        last = dr.select(i_le_e, chi * mu0 / eta_i, chi * mu / eta_e)
        s_over_mu0 = mue / (eta_e * eta_i) * chi / (1.0 - f + f * last)
        return mu0e, mue, s_over_mu0

    def _fr(self, mu0, mu, cos_alpha, wi, wo):
        d, s = wi - wo, wi + wo
        tan_half_g = dr.sqrt(dr.squared_norm(d) / dr.maximum(dr.squared_norm(s), 1e-30))
        p = self._p(cos_alpha)
        b_sh = 1.0
        if self.bs0 > 0.0:
            b_sh = 1.0 + self.bs0 / (1.0 + tan_half_g / self.hs)
        b_cb = 1.0
        if self.bc0 > 0.0:
            z = tan_half_g / self.hc
            tail = dr.select(z < 1e-3, 1.0 - 0.5 * z + z * z / 6.0, (1.0 - dr.exp(-z)) / dr.maximum(z, 1e-30))
            b_cb = 1.0 + self.bc0 * (1.0 + tail) / (2.0 * (1.0 + z) * (1.0 + z))
        if self.rough:
            txy = dr.sqrt((wi.x * wi.x + wi.y * wi.y) * (wo.x * wo.x + wo.y * wo.y))
            cos_psi = dr.select(txy > 1e-12, (wi.x * wo.x + wi.y * wo.y) / dr.maximum(txy, 1e-30), 1.0)
            mu0e, mue, s_over_mu0 = self._shadowing(mu0, mu, cos_psi)
            geom = mu0e * s_over_mu0 / dr.maximum(mu0e + mue, 1e-30)
        else:
            mu0e, mue = mu0, mu
            geom = 1.0 / dr.maximum(mu0 + mu, 1e-12)
        m = self._h(mu0e / self.k) * self._h(mue / self.k) - 1.0
        fr = self.k * self.w / (4.0 * math.pi) * geom * (p * b_sh + m) * b_cb
        return dr.maximum(fr, 0.0)

    def to_string(self):
        return "Hapke[" + ", ".join(f"{k}={getattr(self, k, None)}" for k in self.KEYS) + "]"


def register() -> None:
    """Register the Python BSDFs with the current Mitsuba variant."""
    mi.register_bsdf("lommel_seeliger", lambda props: LommelSeeliger(props))
    mi.register_bsdf("mcewen", lambda props: McEwen(props))
    mi.register_bsdf("hapke", lambda props: Hapke(props))
