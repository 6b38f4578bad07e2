//! The pipelines of the passes that read the drawing shader beside its frames: the plain
//! weave's check and the probes, each built on first use and what it binds.

use super::{CheckParts, ProbeParts, Renderer};
use crate::gpu::error::RenderError;
use crate::gpu::pipeline::{check_pipeline, probe_pipeline, scope_error, storage_entry};

impl Renderer {
    /// The plain weave's check pipeline (built on first use) and what it binds.
    pub(in crate::gpu) fn check_parts(&mut self) -> Result<CheckParts<'_>, RenderError> {
        let active = self.active.as_mut().ok_or(RenderError::NoShader)?;
        if active.check.is_none() {
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            let pipeline = check_pipeline(&self.device, &self.draw_layout, &active.module);
            if let Some(e) = scope_error(scope) {
                return Err(RenderError::Wgpu(e));
            }
            active.check = Some(pipeline);
        }
        let active = self.active.as_ref().expect("checked above");
        Ok(CheckParts {
            pipeline: active.check.as_ref().expect("built above"),
            uniforms: &active.bind_group,
            params: &active.params,
            frame: &self.frame,
        })
    }

    /// The pipeline of compute entry point `entry` for the drawing shader (built on first use)
    /// and what it binds; with `prefilter`, its layout has the prefilter's maps at group 3.
    pub(in crate::gpu) fn probe_parts(
        &mut self,
        entry: &'static str,
        prefilter: bool,
    ) -> Result<ProbeParts<'_>, RenderError> {
        let active = self.active.as_ref().ok_or(RenderError::NoShader)?;
        let limits = self.device.limits();
        if limits.max_storage_buffers_per_shader_stage < 2
            || limits.max_compute_workgroups_per_dimension == 0
        {
            return Err(RenderError::Unsupported(
                "this adapter has no compute shaders with storage buffers (as on WebGL2); \
                 the probe needs them",
            ));
        }
        if !active.compute.contains_key(entry) {
            let io = self.probe_layout.get_or_insert_with(|| {
                self.device
                    .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                        label: Some("punos probe io"),
                        entries: &[storage_entry(0, true), storage_entry(1, false)],
                    })
            });
            let maps = prefilter.then_some(&self.prefilter_layout);
            let layout = self
                .device
                .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("punos probe"),
                    bind_group_layouts: &[Some(&self.uniforms_layout), Some(io), None, maps],
                    immediate_size: 0,
                });
            // A program that binds more than the layout holds is refused here, not left to
            // hand back zeros.
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
            let pipeline = probe_pipeline(&self.device, &layout, &active.module, entry);
            if let Some(e) = scope_error(scope) {
                return Err(RenderError::Wgpu(e));
            }
            self.active
                .as_mut()
                .expect("checked above")
                .compute
                .insert(entry, pipeline);
        }
        let active = self.active.as_ref().expect("checked above");
        Ok(ProbeParts {
            pipeline: &active.compute[entry],
            io_layout: self.probe_layout.as_ref().expect("built above"),
            uniforms: &active.bind_group,
            params: &active.params,
            frame: &self.frame,
        })
    }
}
