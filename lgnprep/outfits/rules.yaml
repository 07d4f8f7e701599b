# Combination rules: which garment categories are worn together, and in which order.
# `layers` lists garments from the inside out (layer 1 is next to the body; the body is layer 0
# and every garment covers it). `covers` lists [outer, inner] layer numbers; without it every
# layer covers every layer inside it.
# `sleeve_rule: inner_not_shorter`: an inner layer's sleeves are never shorter than an outer
# layer's (else nothing in the image shows the inner sleeve's length).
# `looseness_rule: outer_not_tighter`: a garment lies no closer to the body (its median gap in the
# library) than any garment it covers (each is draped alone: a tight coat over a loose dress
# squeezed the dress in by up to 25 cm). `none` turns it off.
sleeve_rule: inner_not_shorter
looseness_rule: outer_not_tighter
combinations:
  - name: shirt_tucked_into_pant      # the pant covers the tucked shirt at the waist
    layers: [shirt, pant]
  - name: shirt_over_pant
    layers: [pant, shirt]
  - name: shirt_pant_coat
    layers: [shirt, pant, coat]
  - name: shirt_over_pant_coat
    layers: [pant, shirt, coat]
  - name: shirt_skirt                 # the skirt covers the tucked shirt at the waist
    layers: [shirt, skirt]
  - name: shirt_over_skirt
    layers: [skirt, shirt]
  - name: dress
    layers: [dress]
  - name: dress_coat
    layers: [dress, coat]
