"""The segmenter: Segment Anything, official (vit_b / vit_l / vit_h, segment-anything's own modules and checkpoints)
or the project's small SAM (MINI_SAM_CONFIG), and running it on batches of box prompts from many frames at once (one
image-encoder call for the frames, one prompt-encoder + mask-decoder call for all their boxes)."""

import time
from functools import partial
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from segment_anything import sam_model_registry
from segment_anything.modeling import ImageEncoderViT, MaskDecoder, PromptEncoder, Sam, TwoWayTransformer
from segment_anything.utils.transforms import ResizeLongestSide

from perception.boxes import box_masks
from perception.weights import (
    DEFAULT_SAM_CHECKPOINT,
    DEFAULT_SAM_TYPE,
    SAM_CHECKPOINTS,
    download_sam_checkpoint,
    load_sam_state,
    load_torch_file,
)

# the project's small SAM, same modules as the official ones, shrunk to 128x128 frames (no upscaling): patch 16
# (an 8x8 token grid, like the official 64x64 grid at 1024 px, 32x32 low-res masks), a 4-block ViT of width 128 with
# global attention and relative positions, prompt/decoder width 64 (decoder MLP 256); sized so that the SAM part of
# batched perception of 8 frames and ~13 boxes costs ~20 ms on one CPU thread.
# box_mask_prompt: each box is also given as SAM's dense (mask) prompt, the filled box at the mask-input
# resolution; a SAM trained from scratch on a few minutes of CPU learns from that prior far faster than from the
# two box-corner tokens alone (the official checkpoints are used without it)
# box_logit_prior: the mask logits at the frame's resolution get + prior inside the box and - prior outside, so the
# decoder predicts a correction of the filled box (trained from a zero output layer, it starts at the box): an 8x8
# token grid cannot draw the edges of objects a few pixels wide, the box can; 0 (older checkpoints) = off
MINI_SAM_CONFIG = dict(
    img_size=128,
    patch_size=16,
    encoder_embed_dim=128,
    encoder_depth=4,
    encoder_num_heads=4,
    prompt_embed_dim=64,
    decoder_mlp_dim=256,
    decoder_num_heads=4,
    use_rel_pos=True,
    box_mask_prompt=True,
    box_logit_prior=4.0,
)


def build_sam_mini(checkpoint=None, **overrides):
    """The project's small SAM (segment_anything's own modules, shrunk); a checkpoint carries its config. An
    img_size override builds it at another input size, the checkpoint's position embeddings interpolated to its
    grid (e.g. 256 px: a 16x16 grid, 64x64 low-res masks, from weights trained at 128)."""
    state = None
    cfg = dict(MINI_SAM_CONFIG)
    if checkpoint is not None:
        ckpt = load_torch_file(checkpoint, "a mini SAM checkpoint")
        if not (isinstance(ckpt, dict) and isinstance(ckpt.get("config"), dict) and "model" in ckpt):
            raise ValueError(
                f"SAM checkpoint '{checkpoint}': not a mini SAM checkpoint (no config and model; "
                f"python -m perception.train_sam writes one)"
            )
        cfg["box_logit_prior"] = 0.0  # checkpoints from before the prior have no such key
        cfg.update(ckpt["config"])
        state = ckpt["model"]
    cfg.update(overrides)
    if state is not None and cfg["img_size"] != ckpt["config"].get("img_size", MINI_SAM_CONFIG["img_size"]):
        # another input size (a finer token grid for larger frames): the position embeddings are interpolated
        state = _resize_sam_state({k: v.float() for k, v in state.items()}, cfg["img_size"], cfg["patch_size"])
    s, p, d = cfg["img_size"], cfg["patch_size"], cfg["prompt_embed_dim"]
    sam = Sam(
        image_encoder=ImageEncoderViT(
            img_size=s,
            patch_size=p,
            embed_dim=cfg["encoder_embed_dim"],
            depth=cfg["encoder_depth"],
            num_heads=cfg["encoder_num_heads"],
            mlp_ratio=4,
            norm_layer=partial(torch.nn.LayerNorm, eps=1e-6),
            qkv_bias=True,
            use_rel_pos=cfg["use_rel_pos"],
            window_size=0,
            out_chans=d,
        ),
        prompt_encoder=PromptEncoder(
            embed_dim=d, image_embedding_size=(s // p, s // p), input_image_size=(s, s), mask_in_chans=16
        ),
        mask_decoder=MaskDecoder(
            num_multimask_outputs=3,
            transformer=TwoWayTransformer(
                depth=2, embedding_dim=d, mlp_dim=cfg["decoder_mlp_dim"], num_heads=cfg["decoder_num_heads"]
            ),
            transformer_dim=d,
            iou_head_depth=3,
            iou_head_hidden_dim=d,
        ),
        pixel_mean=[123.675, 116.28, 103.53],
        pixel_std=[58.395, 57.12, 57.375],
    )
    sam.config = cfg
    if state is not None:
        load_sam_state(sam, state, checkpoint, "a mini SAM checkpoint")
    return sam.eval()


def _resize_sam_state(state, img_size, patch_size=16):
    """Interpolate a checkpoint's absolute and (global-attention) relative position embeddings for an image
    encoder built at another input size (official checkpoints: 64x64 at 1024 px; the mini SAM's: its own grid)."""
    state = dict(state)
    g = img_size // patch_size
    pos = state["image_encoder.pos_embed"]  # (1, g0, g0, C): 64 x 64 in the official checkpoints
    if pos.shape[1] != g:
        state["image_encoder.pos_embed"] = F.interpolate(
            pos.permute(0, 3, 1, 2), (g, g), mode="bicubic", align_corners=False
        ).permute(0, 2, 3, 1)
        for k, v in state.items():
            if ".rel_pos_" in k and v.shape[0] == 2 * pos.shape[1] - 1:  # global blocks; windowed ones keep 2*14-1
                state[k] = F.interpolate(v.T[None], 2 * g - 1, mode="linear", align_corners=False)[0].T
    return state


def build_sam(sam_type=DEFAULT_SAM_TYPE, checkpoint=DEFAULT_SAM_CHECKPOINT, img_size=None):
    """segment_anything's `sam_model_registry[sam_type](checkpoint)` for vit_b/vit_l/vit_h, or the project's "mini".
    checkpoint None = random init (speed tests); an official file name that is not a local path is fetched with
    `download_sam_checkpoint`. img_size (official types) builds the encoder at another input size."""
    if sam_type == "mini":
        if checkpoint is not None and not Path(checkpoint).exists():
            raise FileNotFoundError(
                f"SAM checkpoint '{checkpoint}' not found; the project's MiniThor SAM is "
                f"{DEFAULT_SAM_CHECKPOINT} (train it with python -m perception.train_sam)."
            )
        return build_sam_mini(checkpoint)
    if sam_type not in SAM_CHECKPOINTS:
        raise ValueError(f"unknown sam_type '{sam_type}'; valid: mini, {', '.join(SAM_CHECKPOINTS)}")
    if checkpoint is not None and not Path(checkpoint).exists():
        if Path(checkpoint).name != Path(SAM_CHECKPOINTS[sam_type][0]).name:
            raise FileNotFoundError(
                f"SAM checkpoint '{checkpoint}' not found; the official {sam_type} weights are "
                f"{SAM_CHECKPOINTS[sam_type][0]}."
            )
        checkpoint = download_sam_checkpoint(sam_type)
    kind = f"a segment-anything {sam_type} checkpoint"
    state = None if checkpoint is None else load_torch_file(checkpoint, kind)
    sam = sam_model_registry[sam_type](None)
    if img_size is None or img_size == 1024:
        if state is not None:
            load_sam_state(sam, state, checkpoint, kind)
        return sam.eval()
    enc = sam.image_encoder
    blocks = enc.blocks
    new = {
        "vit_b": (768, 12, 12, [2, 5, 8, 11]),
        "vit_l": (1024, 24, 16, [5, 11, 17, 23]),
        "vit_h": (1280, 32, 16, [7, 15, 23, 31]),
    }[sam_type]
    sam.image_encoder = ImageEncoderViT(
        depth=new[1],
        embed_dim=new[0],
        img_size=img_size,
        mlp_ratio=4,
        norm_layer=partial(torch.nn.LayerNorm, eps=1e-6),
        num_heads=new[2],
        patch_size=16,
        qkv_bias=True,
        use_rel_pos=True,
        global_attn_indexes=new[3],
        window_size=14,
        out_chans=256,
    )
    del enc, blocks
    g = img_size // 16
    sam.prompt_encoder.image_embedding_size = (g, g)
    sam.prompt_encoder.input_image_size = (img_size, img_size)
    sam.prompt_encoder.mask_input_size = (4 * g, 4 * g)
    if state is not None:
        if not isinstance(state, dict) or "image_encoder.pos_embed" not in state:
            raise ValueError(f"SAM checkpoint '{checkpoint}': not {kind} (no image_encoder.pos_embed)")
        load_sam_state(sam, _resize_sam_state(state, img_size), checkpoint, kind)
    return sam.eval()


def _decode(mask_decoder, image_embeddings, image_pe, sparse, dense, multimask_output):
    """MaskDecoder.forward for a batch of prompts that each bring their own image embedding (the official code
    repeats one image's embedding per prompt, so it cannot mix frames)."""
    md = mask_decoder
    output_tokens = torch.cat([md.iou_token.weight, md.mask_tokens.weight], dim=0)
    output_tokens = output_tokens.unsqueeze(0).expand(sparse.size(0), -1, -1)
    tokens = torch.cat((output_tokens, sparse.to(output_tokens.dtype)), dim=1)
    src = image_embeddings + dense
    pos_src = image_pe.expand(src.shape[0], -1, -1, -1)
    b, c, h, w = src.shape
    hs, src = md.transformer(src, pos_src, tokens)
    iou_token_out = hs[:, 0, :]
    mask_tokens_out = hs[:, 1 : (1 + md.num_mask_tokens), :]
    src = src.transpose(1, 2).reshape(b, c, h, w)
    upscaled = md.output_upscaling(src)
    hyper_in = torch.stack(
        [md.output_hypernetworks_mlps[i](mask_tokens_out[:, i, :]) for i in range(md.num_mask_tokens)], dim=1
    )
    b, c, h, w = upscaled.shape
    masks = (hyper_in @ upscaled.view(b, c, h * w)).view(b, -1, h, w)
    iou_pred = md.iou_prediction_head(iou_token_out)
    sl = slice(1, None) if multimask_output else slice(0, 1)
    return masks[:, sl], iou_pred[:, sl]


def sam_prompt_decode(sam, embeddings, model_boxes, mask_prompt, multimask_output):
    """SAM's prompt encoder and mask decoder for N box prompts (xyxy in the model's input frame, (N, 4)), each with its
    own image embedding (N, C, h, w) and optional mask prompt (N, 1, 4h, 4w) -> low-res logits, iou; the graph that
    perception/runtime.py exports."""
    sparse, dense = sam.prompt_encoder(points=None, boxes=model_boxes, masks=mask_prompt)
    return _decode(sam.mask_decoder, embeddings, sam.prompt_encoder.get_dense_pe(), sparse, dense, multimask_output)


def sam_embed(sam, frames, transform=None, onnx=None):
    """One image-encoder call for a list/array of equally sized uint8 RGB frames -> (F, C, h, w), input size;
    onnx: a runtime.OnnxSam to run the encoder instead of torch."""
    transform = transform or ResizeLongestSide(sam.image_encoder.img_size)
    if frames[0].shape[0] == frames[0].shape[1] == sam.image_encoder.img_size:
        imgs = np.ascontiguousarray(np.stack(frames))  # what apply_image returns at the same size
    else:
        imgs = np.stack([transform.apply_image(f) for f in frames])  # the predictor's exact (PIL) resize
    x = torch.as_tensor(imgs, device=sam.device).permute(0, 3, 1, 2).contiguous()
    input_size = tuple(x.shape[-2:])
    if onnx is not None:
        return onnx.embed(sam.preprocess(x)), input_size
    dtype = sam.image_encoder.patch_embed.proj.weight.dtype  # bf16 when Perception cast the encoder (CPU)
    emb = sam.image_encoder(sam.preprocess(x).to(dtype))
    return (emb if dtype == torch.float32 else emb.float()), input_size


def box_mask_prompt(sam, boxes):
    """(N, 1, h, w) mask-prompt logits (+1 in the box, -1 outside) at SAM's mask-input resolution, from boxes
    already in the model's input frame (N, 4); `box_masks` at that scale."""
    h, w = sam.prompt_encoder.mask_input_size
    scale = h / sam.image_encoder.img_size
    b = boxes.detach().float().cpu().numpy() * scale
    return torch.as_tensor(box_masks(b, h, w)[:, None] * 2.0 - 1.0, dtype=torch.float32, device=boxes.device)


def uses_box_mask_prompt(sam):
    return bool(getattr(sam, "config", {}).get("box_mask_prompt", False))


def add_box_logit_prior(sam, logits, boxes, H, W):
    """logits (N, M, H, W) at the frame's resolution + the mini SAM's box prior (MINI_SAM_CONFIG) for boxes (N, 4)
    xyxy pixels of the frame; unchanged for SAMs without one (the official checkpoints)."""
    prior = float(getattr(sam, "config", {}).get("box_logit_prior", 0.0))
    if not prior:
        return logits
    b = boxes.detach().float().cpu().numpy() if torch.is_tensor(boxes) else np.asarray(boxes, np.float32)
    inside = torch.as_tensor(box_masks(b, H, W), dtype=logits.dtype, device=logits.device)
    return logits + (prior * (2 * inside - 1))[:, None]


def upscale_masks(sam, low_res, input_size, original_size):
    """`Sam.postprocess_masks` without its second resize where the frame is at SAM's input size (bilinear to the same
    size is a copy): the same logits, bit for bit (tested)."""
    s = sam.image_encoder.img_size
    masks = F.interpolate(low_res, (s, s), mode="bilinear", align_corners=False)
    masks = masks[..., : input_size[0], : input_size[1]]
    if tuple(masks.shape[-2:]) != tuple(original_size):
        masks = F.interpolate(masks, original_size, mode="bilinear", align_corners=False)
    return masks


def sam_decode(
    sam, embeddings, frame_of_box, boxes, input_size, original_size, multimask_output=False, onnx=None, times=None
):
    """One prompt-encoder + mask-decoder call for all boxes (xyxy pixels of the original frames, (N, 4) tensor);
    frame_of_box (N,) indexes `embeddings`. Returns mask logits at the original size (N, M, H, W) (with the mini
    SAM's box prior added, `add_box_logit_prior`), iou (N, M), the decoder's own low-res logits (N, M, h, w).
    onnx: a runtime.OnnxSam to run the prompt encoder and decoder instead of torch (single-mask output only);
    times: a dict that receives sam_mask_decoder_ms, the prompt encoder + mask decoder call alone."""
    transform = ResizeLongestSide(sam.image_encoder.img_size)
    model_boxes = transform.apply_boxes_torch(boxes.to(sam.device, torch.float32), original_size)
    masks = box_mask_prompt(sam, model_boxes) if uses_box_mask_prompt(sam) else None
    t0 = time.perf_counter()
    if onnx is not None and not multimask_output:
        low_res, iou = onnx.decode(embeddings[frame_of_box], model_boxes, masks)
    else:
        low_res, iou = sam_prompt_decode(sam, embeddings[frame_of_box], model_boxes, masks, multimask_output)
    if times is not None:
        times["sam_mask_decoder_ms"] = (time.perf_counter() - t0) * 1000
    logits = upscale_masks(sam, low_res.float(), input_size, original_size)
    return add_box_logit_prior(sam, logits, boxes, *original_size), iou, low_res


@torch.no_grad()
def sam_predict_batched(sam, frames, boxes, multimask_output=False, times=None, onnx=None):
    """Masks for every box of every frame with one encoder and one decoder call.
    frames: (B, H, W, 3) uint8 RGB; boxes: list of B arrays (Ni, 4) xyxy pixels.
    Returns a list of B tuples (mask logits (Ni, M, H, W), iou (Ni, M), low-res logits), as SamPredictor.predict_torch
    (return_logits=True) gives per image; threshold the logits at sam.mask_threshold (0) for masks.
    times: a dict that receives sam_encoder_ms and sam_decoder_ms (CPU wall clock; unsynchronised on CUDA).
    onnx: a runtime.OnnxSam that runs the encoder and (single-mask) decoder instead of torch."""
    B, H, W = len(frames), frames[0].shape[0], frames[0].shape[1]
    m = 3 if multimask_output else 1
    out = [None] * B
    with_boxes = [b for b in range(B) if len(boxes[b])]
    if with_boxes:
        t0 = time.perf_counter()
        emb, input_size = sam_embed(sam, [frames[b] for b in with_boxes], onnx=onnx)
        t1 = time.perf_counter()
        frame_of_box = torch.cat(
            [torch.full((len(boxes[b]),), j, dtype=torch.long) for j, b in enumerate(with_boxes)]
        ).to(sam.device)
        flat = torch.as_tensor(np.concatenate([np.asarray(boxes[b], np.float32) for b in with_boxes]))
        logits, iou, low_res = sam_decode(
            sam, emb, frame_of_box, flat, input_size, (H, W), multimask_output, onnx, times
        )
        if times is not None:
            times["sam_encoder_ms"] = (t1 - t0) * 1000
            times["sam_decoder_ms"] = (time.perf_counter() - t1) * 1000
        splits = [len(boxes[b]) for b in with_boxes]
        for b, lg, io, lr in zip(with_boxes, logits.split(splits), iou.split(splits), low_res.split(splits)):
            out[b] = (lg, io, lr)
    g = sam.prompt_encoder.image_embedding_size
    for b in range(B):
        if out[b] is None:
            out[b] = (torch.zeros(0, m, H, W), torch.zeros(0, m), torch.zeros(0, m, 4 * g[0], 4 * g[1]))
    return out
