//! What a frame is drawn with: the scene's effects, less what holds for the plain weave alone
//! where the loaded pattern is not it (the plain weave's check), and the general filter's maps
//! (the prefilter's bake), each running without blocking where the renderer does not wait.

use super::Renderer;
use crate::gpu::check::{finish_check, CheckState};
use crate::gpu::error::RenderError;
use crate::gpu::prefilter::{prefilter_group, PrefilterLevel, PrefilterState, PREFILTER_SIDE};
use crate::gpu::substitute::{self, Substitution};
use crate::scene::Scene;
use crate::shader::specialise::Reads;
use crate::shader::{ParamLayout, ParamValues};
use web_time::Instant;

/// What a frame of a scene is drawn with besides the scene: the effects drawn, what stands
/// in for what the scene asks and why, and which of the shader's prefilter maps. Two frames
/// of one scene and shader drawn with the same are the same picture, so a viewport waiting
/// for a check or a bake draws again only when this changes.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnWith {
    effects: ParamValues,
    substitutions: Vec<Substitution>,
    maps_shown: u64,
}

impl Renderer {
    /// What a frame of `scene` would be drawn with now, the check and the bake advanced as a
    /// frame advances them.
    pub fn drawn_with(&mut self, scene: &Scene) -> Result<DrawnWith, RenderError> {
        let (effects, substitutions) = self.drawn_effects(scene)?;
        Ok(self.drawn_with_of(&effects, &substitutions))
    }

    /// What the last frame was drawn with.
    pub fn last_drawn_with(&self) -> Option<&DrawnWith> {
        self.last_drawn_with.as_ref()
    }

    pub(super) fn drawn_with_of(
        &self,
        effects: &ParamValues,
        substitutions: &[Substitution],
    ) -> DrawnWith {
        DrawnWith {
            effects: effects.clone(),
            substitutions: substitutions.to_vec(),
            maps_shown: self.active.as_ref().map_or(0, |a| a.maps_shown),
        }
    }

    /// The effects a frame of `scene` is drawn with: the scene's, less what holds for the
    /// plain weave alone where the loaded pattern is not it (see [`Substitution`]). The
    /// check runs only when the scene asks for such an effect, once per shader and
    /// parameter values; until its answer is back (a browser, or a renderer that does not
    /// wait: [`Renderer::wait_for_checks`]) the frame is drawn as for another pattern.
    pub fn drawn_effects(
        &mut self,
        scene: &Scene,
    ) -> Result<(ParamValues, Vec<Substitution>), RenderError> {
        let (effects, mut substituted) = self.plain_weave_effects(scene)?;
        let layout = self.active_layout()?;
        self.prefilter_wanted = substitute::prefilters(layout, &effects);
        if !self.prefilter_wanted {
            return Ok((effects, substituted));
        }
        match self.prefilter_stage(scene)? {
            None => Ok((effects, substituted)),
            Some(why) => {
                let (effects, more) =
                    substitute::substitute(&effects, vec![substitute::PREFILTER_BAKING], why);
                substituted.extend(more);
                Ok((effects, substituted))
            }
        }
    }

    /// Where the prefilter's maps for `scene`'s parameter values and effects stand: None once
    /// there are maps to draw with, else why the frame is drawn without them. A bake starts at
    /// the first frame of new values; until its maps are back (a browser, or a renderer that
    /// does not wait) the frame is drawn with the shader's last maps where there are any, else
    /// supersampled.
    fn prefilter_stage(&mut self, scene: &Scene) -> Result<Option<&'static str>, RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        // The weave file's pattern may read any parameter, and any effect: a change of a
        // parameter or an effect the bake's program reads re-bakes.
        let layout = &active.shader.layout;
        let key = reads_key(active.prefilter_reads(), layout, scene);
        if active.prefilter.as_ref().is_none_or(|(k, _)| *k != key) {
            let run = self.start_prefilter_bake(scene)?;
            let state = PrefilterState::Baking {
                run,
                texels: vec![Default::default(); (PREFILTER_SIDE * PREFILTER_SIDE) as usize],
                started: Instant::now(),
            };
            self.active.as_mut().expect("checked above").prefilter = Some((key, state));
        }
        let (key, mut state) = self
            .active
            .as_mut()
            .and_then(|a| a.prefilter.take())
            .expect("set above");
        let was_ready = matches!(state, PrefilterState::Ready { .. });
        let advanced = state.advance(self, self.wait_for_checks);
        let active = self.active.as_mut().expect("checked above");
        if let PrefilterState::Ready { group, .. } = &state {
            active.prefilter_shown = Some(group.clone());
            if !was_ready {
                active.maps_shown += 1;
            }
        }
        active.prefilter = Some((key, state));
        advanced?;
        Ok(active
            .prefilter_shown
            .is_none()
            .then_some("the prefilter's bake of the loaded pattern is running"))
    }

    /// Group 3 of a frame drawn with `effects`: the prefilter's maps where it filters.
    pub(super) fn prefilter_drawn(&self, effects: &ParamValues) -> &wgpu::BindGroup {
        // The shader's own layout, borrowed: this runs for every frame drawn.
        match &self.active {
            Some(a) if substitute::prefilters(&a.shader.layout, effects) => {
                a.prefilter_shown.as_ref().unwrap_or(&self.no_prefilter)
            }
            _ => &self.no_prefilter,
        }
    }

    /// Group 3 with the prefilter's maps of `scene` (drawn with `aa_mode = prefilter`),
    /// baked first where they are not, waiting for them.
    pub(in crate::gpu) fn prefilter_baked(
        &mut self,
        scene: &Scene,
    ) -> Result<wgpu::BindGroup, RenderError> {
        let mut baked = scene.clone();
        let layout = self.active_layout()?;
        baked
            .set_text(layout, "aa_mode", "prefilter")
            .map_err(|e| RenderError::Size(e.to_string()))?;
        let wait = std::mem::replace(&mut self.wait_for_checks, true);
        let drawn = self.drawn_effects(&baked);
        self.wait_for_checks = wait;
        drawn?;
        self.active
            .as_ref()
            .and_then(|a| a.prefilter_shown.clone())
            .ok_or(RenderError::Unsupported(
                "the prefilter's maps of this scene did not bake",
            ))
    }

    /// The drawing shader's parameter layout.
    fn active_layout(&self) -> Result<&ParamLayout, RenderError> {
        Ok(&self
            .active
            .as_ref()
            .ok_or(RenderError::NoShader)?
            .shader
            .layout)
    }

    /// Group 3 without the prefilter's maps: for a program that reaches them only on a
    /// path the effects switch off (parallax, whose height may be prefiltered).
    pub(in crate::gpu) fn no_prefilter_group(&self) -> wgpu::BindGroup {
        self.no_prefilter.clone()
    }

    /// Group 3 for the chain `levels`.
    pub(in crate::gpu) fn prefilter_group_of(&self, levels: &[PrefilterLevel]) -> wgpu::BindGroup {
        prefilter_group(&self.device, &self.queue, &self.prefilter_layout, levels)
    }

    /// How long the prefilter's last bake took, from its start to its maps' upload, once
    /// they are ready.
    pub fn prefilter_bake_time(&self) -> Option<web_time::Duration> {
        match self.active.as_ref()?.prefilter.as_ref()? {
            (_, PrefilterState::Ready { took, .. }) => Some(*took),
            _ => None,
        }
    }

    /// The effects of `scene` less what holds for the plain weave alone where the loaded
    /// pattern is not it.
    fn plain_weave_effects(
        &mut self,
        scene: &Scene,
    ) -> Result<(ParamValues, Vec<Substitution>), RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        let layout = &active.shader.layout;
        let asked = substitute::plain_weave_only(layout, &scene.effects);
        if asked.is_empty() {
            return Ok((scene.effects.clone(), Vec::new()));
        }
        let key = reads_key(active.check_reads(), layout, scene);
        if active.plain_weave.as_ref().is_none_or(|(k, _)| *k != key) {
            let state = self.start_plain_weave_check(scene)?;
            let active = self.active.as_mut().expect("checked above");
            active.plain_weave = Some((key, state));
        }
        let active = self.active.as_mut().expect("checked above");
        let (_, state) = active.plain_weave.as_mut().expect("set above");
        if let CheckState::Running(read) = state {
            match finish_check(&self.device, read, self.wait_for_checks)? {
                Some(verdict) => *state = CheckState::Done(verdict),
                None => {
                    // Supersampled meanwhile: the prefilter's bake would be wasted on the
                    // plain weave, which is what a check most often finds.
                    let meanwhile = asked.into_iter().map(substitute::while_checking).collect();
                    return Ok(substitute::substitute(
                        &scene.effects,
                        meanwhile,
                        "the check that the loaded pattern is the plain weave is running",
                    ));
                }
            }
        }
        match state {
            CheckState::Done(Err(why)) => Ok(substitute::substitute(&scene.effects, asked, why)),
            _ => Ok((scene.effects.clone(), Vec::new())),
        }
    }

    /// Whether frames wait for the plain weave's check (the default on native: a picture,
    /// a bench, a test); a window that does not keeps drawing while it runs.
    pub fn wait_for_checks(&mut self, wait: bool) {
        self.wait_for_checks = wait;
    }

    /// Whether the plain weave's check or the prefilter's bake is on its way: the next frame
    /// may draw otherwise.
    pub fn checking(&self) -> bool {
        self.active.as_ref().is_some_and(|a| {
            a.plain_weave
                .as_ref()
                .is_some_and(|(_, state)| matches!(state, CheckState::Running(_)))
                || self.prefilter_wanted
                    && a.prefilter
                        .as_ref()
                        .is_some_and(|(_, state)| matches!(state, PrefilterState::Baking { .. }))
        })
    }
}

/// What a program that reads `reads` (every parameter and effect where `None`) depends on
/// among `scene`'s values: the bytes of the parameters it reads, then its effects' values.
fn reads_key(reads: Option<&Reads>, layout: &ParamLayout, scene: &Scene) -> Vec<u8> {
    let params = layout.encode(&scene.params);
    let mut key = reads.map_or(params.clone(), |r| r.params_key(&params));
    for (name, bits) in super::effects_read(reads, layout, &scene.effects) {
        key.extend(name.bytes().chain(bits.to_le_bytes()));
    }
    key
}
