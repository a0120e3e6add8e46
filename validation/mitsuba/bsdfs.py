"""Reflectance models of CONVENTIONS section 3 that Mitsuba 3 has no plugin for, as Python BSDFs.

Import this module only after ``mi.set_variant()``: the classes derive from the variant's
``mi.BSDF``. ``register()`` makes them loadable as ``{"type": "lommel_seeliger", ...}`` and
``{"type": "mcewen", ...}``.

Mitsuba's BSDF interface, as these models use it (in the local shading frame, z = normal):
``si.wi`` points toward the viewer (so its cosine is μ), ``wo`` toward the light (cosine μ0);
``eval`` returns f_r·cos θ_o, ``sample`` returns the sampled ``wo`` and the weight
f_r·cos θ_o / pdf. Both models are one-sided (zero below the surface on either side), like the
built-in ``diffuse``. Directions are sampled from the cosine-weighted hemisphere.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi


class _OneSidedDiffuse(mi.BSDF):
    """Shared machinery: cosine-weighted sampling and the validity mask; ``_fr`` is the model."""

    def __init__(self, props: mi.Properties) -> None:
        super().__init__(props)
        if not props.has_property("albedo"):
            raise ValueError(f"{type(self).__name__}: 'albedo' is required")
        self.albedo = float(props["albedo"])
        if not 0.0 <= self.albedo <= 1.0:
            raise ValueError(f"{type(self).__name__}: albedo must be in [0, 1], got {self.albedo}")
        flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
        self.m_flags = flags
        self.m_components = [flags]

    def _fr(self, mu0, mu, cos_alpha):
        raise NotImplementedError

    def _value(self, si, wo, active):
        mu = mi.Frame3f.cos_theta(si.wi)
        mu0 = mi.Frame3f.cos_theta(wo)
        valid = active & (mu > 0.0) & (mu0 > 0.0)
        # Local phase angle: between the directions toward the light and toward the viewer.
        cos_alpha = dr.clip(dr.dot(si.wi, wo), -1.0, 1.0)
        fr = self._fr(mu0, mu, cos_alpha)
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

    def _fr(self, mu0, mu, cos_alpha):
        return self.albedo / (4.0 * math.pi * dr.maximum(mu0 + mu, 1e-12))

    def to_string(self):
        return f"LommelSeeliger[albedo={self.albedo}]"


class McEwen(_OneSidedDiffuse):
    """Lunar-Lambert (GIANT's form): f_r = (ρ/π)·[(1−β) + 2β/(μ0+μ)], β = exp(−α/60°)."""

    def _fr(self, mu0, mu, cos_alpha):
        alpha_deg = dr.acos(cos_alpha) * (180.0 / math.pi)
        beta = dr.exp(-alpha_deg / 60.0)
        return (self.albedo / math.pi) * ((1.0 - beta) + 2.0 * beta / dr.maximum(mu0 + mu, 1e-12))

    def to_string(self):
        return f"McEwen[albedo={self.albedo}]"


def register() -> None:
    """Register the Python BSDFs with the current Mitsuba variant."""
    mi.register_bsdf("lommel_seeliger", lambda props: LommelSeeliger(props))
    mi.register_bsdf("mcewen", lambda props: McEwen(props))
