<!-- expect-line: 7 ; expect-message: attribute 'y' of <vector name="up">: expected a number, got 'one' ; the bad attribute of an element spanning lines 4-7 is on line 7 -->
<scene version="3.0.0">
    <sensor type="perspective">
        <vector name="up"
                x="0"
                z="0"
                y="one"/>
    </sensor>
</scene>
