# weights: imagenet (torchvision's pretrained file; downloads where there is network), random (seeded init),
# auto (imagenet where torchvision's cache has the file, else random). The features metrics say which was used.
# pixels is the control without a CNN: it has no weights, and takes only auto (its metrics say 'none').
# trunk_seed: which seeded draw of random weights (0: the committed one; no effect on ImageNet weights, refused there).
backbones:
  resnet50: {weights: auto, trunk_seed: 0}
  vgg16: {weights: auto, trunk_seed: 0}
  vgg19: {weights: auto, trunk_seed: 0}
  mobilenet_v2: {weights: auto, trunk_seed: 0}
  densenet121: {weights: auto, trunk_seed: 0}
  resnext50_32x4d: {weights: auto, trunk_seed: 0}
  mnasnet1_0: {weights: auto, trunk_seed: 0}
  pixels: {weights: auto, trunk_seed: 0}
