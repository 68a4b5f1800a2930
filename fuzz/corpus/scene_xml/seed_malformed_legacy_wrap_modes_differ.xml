<!-- expect-line: 5 ; expect-message: expected one wrap_mode for both ; different wrap modes in u and v (Mitsuba 0.5 only) -->
<scene version="0.5.0">
    <texture type="bitmap" id="wood">
        <string name="wrapModeU" value="clamp"/>
        <string name="wrapModeV" value="repeat"/>
    </texture>
</scene>
