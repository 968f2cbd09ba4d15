features:
  layer: stride16      # final: the trunk's last map (7 x 7); stride16: the map before it (14 x 14)
  batch_size: 32
  precision: auto      # auto: bf16 where the CPU has native bf16 (avx512_bf16 / amx_bf16), else fp32
  scale_images: 64     # images whose per-channel spread sets the scale before float16
  compile: true        # compiled with frozen weights (about 3x eager), kept on disk: built once per machine, backbone,
                       # batch size and thread count (15-60 s), then loaded in milliseconds (pickbench/vision/trunk_cache.py)
  trunk_batch: 0       # images per trunk pass; 0: 64 on a GPU; on a CPU by its flags: 32 with native bf16, else 2 (AVX2
                       # EPYC the smaller the batch the faster: 2 beat 8 by 1.1-1.6x, 8 beat 32 by 1.04-1.7x; README)
  device: auto         # auto: cuda where torch sees a CUDA GPU (trunks run eager there), else cpu
