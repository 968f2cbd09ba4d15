# weights: imagenet (torchvision's pretrained file; downloads where there is network), random (seeded init),
# auto (imagenet where torchvision's cache has the file, else random). The features metrics say which was used.
# pixels is the control without a CNN: it has no weights, and takes only auto (its metrics say 'none').
backbones:
  resnet50: {weights: auto}
  vgg16: {weights: auto}
  vgg19: {weights: auto}
  mobilenet_v2: {weights: auto}
  densenet121: {weights: auto}
  resnext50_32x4d: {weights: auto}
  mnasnet1_0: {weights: auto}
  pixels: {weights: auto}
