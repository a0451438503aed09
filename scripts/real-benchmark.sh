# The real-texture benchmark's scene settings, sourced from the repository
# root by scripts/bench-accuracy.sh and scripts/bench-per-structure.sh so that
# every survey of it is made alike. Defines:
#   photos  --texture-image for each checked texture PNG (scripts/real-textures.sh)
#   SCENE   the camera, scale range and texture split of every survey
#   MARKER  the printed marker of the marker photos (lise synth and lise label)
photos=()
for f in "$(scripts/real-textures.sh)"/*.png; do photos+=(--texture-image "$f"); done
SCENE=(--texture-split 0.5 --texture-px-per-mm 3.1 --structures 15 --size 1600x1200 --px-per-mm 0.5:2.5 --tilt-deg 0:15)
MARKER=(--marker-mm 94 --dictionary 5X5_100)
