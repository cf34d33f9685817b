"""``fwcli export``: a trained policy as ONNX graphs (and int8), with a manifest and a parity check."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from fwcli.cli.common import err_console, out_console


def export(
    method: Annotated[str | None, typer.Option(help="A shipped policy of ours: ipo, ppo, dagger or a variant (default: the default method, as evaluate flies it).")] = None,
    weights: Annotated[Path | None, typer.Option(help="A training run's policy file to export instead of the shipped one.", dir_okay=False)] = None,
    graph_format: Annotated[str, typer.Option("--format", help="The graph format: onnx (opset 17; the one there is today).")] = "onnx",
    int8: Annotated[bool, typer.Option(help="Also an int8 graph, onnxruntime's static quantisation calibrated on validation-world frames.")] = False,
    int8_stages: Annotated[str | None, typer.Option(help="The encoder stages (0-3) the int8 graph quantises, comma-separated, e.g. 2 or 2,3 (default: the policy's own choice in its manifest, else 2,3); the rest stays fp32.")] = None,
    check: Annotated[int, typer.Option(help="Depth frames (of training worlds, x10 random states each) to check the graphs against torch on; 0: none.", min=0)] = 200,
    out: Annotated[Path | None, typer.Option(help="Directory for the graphs and export.json (default runs/export/METHOD).", file_okay=False)] = None,
) -> None:
    """Export a trained policy to ONNX (and int8), checked against torch.

    Writes policy.onnx (depth + state features -> action logits), encoder.onnx, actor.onnx,
    and with --int8 policy-int8.onnx; export.json names the inputs, their shapes and units, and
    the weights' SHA-256."""
    from fwcli.deploy.export import check_frames, parity
    from fwcli.deploy.export import export as run_export
    from fwcli.errors import UserError

    if graph_format != "onnx":
        raise UserError(f"--format {graph_format}: fwcli exports onnx only (RKNN, TensorRT and the like convert from it)")

    try:
        stages = None if int8_stages is None else tuple(int(s) for s in int8_stages.split(","))
    except ValueError:
        raise UserError(f"--int8-stages {int8_stages}: comma-separated stage numbers, e.g. 2,3") from None
    if stages is not None and not int8:
        raise UserError("--int8-stages shapes the int8 graph: add --int8")
    from fwcli.methods.registry import default_method

    method = method or default_method()
    from fwcli.deploy.runtime import USER_EXPORT_ROOT

    folder = out or USER_EXPORT_ROOT / method
    weights_stem = None if weights is None else weights.with_suffix("")
    with err_console.status(f"exporting {method}") as status:
        manifest = run_export(method, folder, int8, weights_stem, on_step=status.update, stages=stages)
        if check:
            status.update(f"checking against torch on {check} frames of training worlds")
        result = parity(method, folder, check_frames(check), weights=weights_stem) if check else None
    quantized = f" (int8: {manifest['int8']['quantized']})" if manifest["int8"] else ""
    out_console.print(f"wrote {', '.join(manifest['graphs'])} and export.json in {folder}{quantized}")
    if result:
        line = f"against torch on {result['states']} states: fp32 max |logit diff| {result['fp32_max_abs_logit_diff']:.2e}, " \
               f"actions agree {100 * result['fp32_action_agreement']:.2f} %"
        if "int8_action_agreement" in result:
            line += (f"; int8 max |logit diff| {result['int8_max_abs_logit_diff']:.2f}, actions agree "
                     f"{100 * result['int8_action_agreement']:.2f} % (median gap of torch's top two logits "
                     f"{result['median_top2_logit_margin']:.2f})")
        out_console.print(line)
